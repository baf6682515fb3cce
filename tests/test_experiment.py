"""``sb3_robust.zoo.experiment`` builds from a yml what the command line builds from it."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust import RDDPG
from sb3_robust.zoo import experiment, hyperparams_file


def test_python_path_trains_the_yml_the_command_line_trains(tmp_path: Path) -> None:
    with open(hyperparams_file("rddpg")) as f:
        entry = yaml.load(f, Loader=yaml.UnsafeLoader)["QuadTrack-v0"]  # rl-zoo3's loader (!!float tags)
    flags = ("-n", "400", "--eval-freq", "-1")
    manager = experiment("rddpg", "QuadTrack-v0", *flags, seed=3, log_folder=str(tmp_path))
    model, saved = manager.setup_experiment()
    assert isinstance(model, RDDPG) and model.seed == 3
    # the yml's own values reach the model and its batched env, not the class defaults
    assert model.eta == entry["eta"] and model.batch_size == entry["batch_size"]
    assert model.target_aggregation == entry["target_aggregation"]
    assert isinstance(model.get_env().unwrapped, QuadTrackVecEnv)
    assert model.get_env().num_envs == entry["n_envs"]
    assert saved["n_envs"] == entry["n_envs"]
    manager.learn(model)
    manager.save_trained_model(model)
    assert model.num_timesteps >= 400
    saved_model = next(tmp_path.glob("rddpg/QuadTrack-v0_*/QuadTrack-v0.zip"))
    assert RDDPG.load(saved_model).eta == entry["eta"]


def test_python_path_refuses_what_the_command_line_refuses(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as error:
        experiment("rddpg", "QuadTrack-v0", "-n", "0", log_folder=str(tmp_path))
    assert error.value.code == 2
