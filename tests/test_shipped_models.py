"""The shipped models (trained_agents/, rl-zoo3's layout) load and fly the paper's env."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import gym_quad_adv

AGENTS = Path(__file__).resolve().parent.parent / "trained_agents"
SHIPPED = sorted(AGENTS.glob("*/QuadTrack-v0_*/QuadTrack-v0.zip"))


def test_every_recipe_algorithm_ships_three_seeds():
    found = {(path.parent.parent.name, path.parent.name) for path in SHIPPED}
    for algo in ("td3", "rddpg"):
        assert {(algo, f"QuadTrack-v0_{seed}") for seed in (1, 2, 3)} <= found, f"{algo}: {sorted(found)}"
    for path in SHIPPED:  # what enjoy reads beside each model
        assert (path.parent / "QuadTrack-v0" / "config.yml").is_file()
        assert (path.parent / "QuadTrack-v0" / "args.yml").is_file()


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.parent.name}-{p.parent.name}")
def test_a_shipped_model_flies_nominal_episodes_of_both_trajectories(path):
    from sb3_robust import benchmark
    from sb3_robust.evaluation import env_factory, evaluate

    model = benchmark.load_policy(f"{path.parent.parent.name}:{path}", gym_quad_adv.make_quad_track())[0]
    table, _ = evaluate(
        {"shipped": [model]},
        env_factory("QuadTrack-v0"),
        trajectories=("traj1", "traj2"),
        n_episodes=4,
        disturbance="none",
        bound=0.2,
        seed=0,
        record=(),
        progress=False,
        backend="batched",
    )
    assert len(table) == 8
    assert not table["failed"].any(), table
    assert (table["length"] == 480).all()
    # the model is the one its shipped tables describe: the same seed gives the same first episodes
    recorded = pd.read_csv(path.parent / "benchmark" / "nominal" / "episodes.csv")
    both = table.merge(
        recorded[recorded["episode"] < 4], on=["trajectory", "episode"], suffixes=("", "_shipped")
    )
    assert len(both) == 8
    np.testing.assert_allclose(both["cost"], both["cost_shipped"], rtol=1e-6)
    # the learning-to-fly models fly tightly; a baseline of the comparison may fly loosely (RDPG seed 4:
    # about 1070 a nominal episode, without failing), which its tables and the results page show
    if path.parent.parent.name in ("td3", "rddpg"):
        assert table["cost"].max() < 300


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: f"{p.parent.parent.name}-{p.parent.name}")
def test_a_shipped_run_carries_what_its_evaluation_needs(path):
    """The model acts on the plain env's own spaces (no training wrapper changes them), at full authority,
    and its run records every training-side option it was trained with."""
    from sb3_robust import benchmark
    from sb3_robust.zoo.ship import read_run_args

    plain = gym_quad_adv.make_quad_track()
    model = benchmark.load_policy(f"{path.parent.parent.name}:{path}", plain)[0]
    assert model.observation_space == plain.observation_space
    assert model.action_space == plain.action_space  # [-1, 1]^4: the paper's full RPM range
    config = read_run_args(path.parent / "QuadTrack-v0" / "config.yml")
    randomised = {"disturbance": "uniform"} if path.parent.parent.name == "td3_dr" else {}  # TD3-DR's own
    assert config["env_kwargs"] == {"max_position_error": 1.0, **randomised}
    assert [next(iter(w)) for w in config["env_wrapper"]] == ["gym_quad_adv.training.FlightReward"]
    assert "action_scale" not in str(config)  # trained at full authority: nothing to carry to deployment
    assert read_run_args(path.parent / "QuadTrack-v0" / "args.yml")["seed"] == int(path.parent.name[-1])
