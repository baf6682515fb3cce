"""Bad input gets a clear error naming the problem, before any work is done or lost (issue: bad input)."""

import os

import gymnasium as gym
import pytest

import gym_quad_adv  # noqa: F401
from sb3_robust import benchmark
from sb3_robust.zoo import cli


@pytest.mark.parametrize("steps", ["-5", "0"])
def test_train_rejects_a_non_positive_budget(steps, capsys):
    # rl-zoo3 reads -n <= 0 as "train the yml's n_timesteps"
    with pytest.raises(SystemExit) as exit_info:
        cli.prepare_argv(["--algo", "td3", "--env", "QuadTrack-v0", "-n", steps], "train", "sb3-robust-train")
    assert exit_info.value.code == 2
    assert f"-n/--n-timesteps must be a positive number of steps, got {steps}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("param", "message"),
    [
        ("batch_size:0", "batch_size=0 must be an integer >= 1"),
        ("buffer_size:0", "buffer_size=0 must be an integer >= 1"),
        ("learning_starts:-1", "learning_starts=-1 must be an integer >= 0"),
        ("train_freq:0", "train_freq=0 must be an integer >= 1"),
    ],
)
@pytest.mark.parametrize("algo", ["td3", "rddpg"])
def test_train_rejects_sizes_that_never_train(algo, param, message, capsys):
    argv = ["--algo", algo, "--env", "QuadTrack-v0", "-params", param]
    with pytest.raises(SystemExit):
        cli.prepare_argv(argv, "train", "sb3-robust-train")
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("algo_name", ["RDDPG", "RDPG", "RARL", "PRMDP", "NRMDP"])
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"batch_size": 0}, "batch_size"),
        ({"buffer_size": 0}, "buffer_size"),
        ({"train_freq": (0, "step")}, "train_freq"),
    ],
)
def test_two_player_algorithms_reject_sizes_that_never_train(algo_name, kwargs, name):
    import sb3_robust

    with pytest.raises(ValueError, match=name):
        getattr(sb3_robust, algo_name)("MlpPolicy", gym.make("LinearGame-v0"), **kwargs)


def test_benchmark_checks_the_output_folder_before_any_episode(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    os.chmod(locked, 0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores the mode bits: use a path under a file instead
            out = tmp_path / "a_file" / "out"
            (tmp_path / "a_file").write_text("")
        else:
            out = locked / "out"
        code = benchmark.main(["controller", "--episodes", "2", "--out", str(out), "--no-progress"])
    finally:
        os.chmod(locked, 0o700)
    assert code == 2
    err = capsys.readouterr().err
    assert f"--out {out} cannot be written" in err and "choose a writable folder" in err


def test_benchmark_rejects_a_repeated_trajectory(tmp_path, capsys):
    argv = ["controller", "--trajectories", "traj1", "traj1", "--episodes", "2", "--out", str(tmp_path)]
    assert benchmark.main([*argv, "--no-progress"]) == 2
    assert "repeat a name, whose episodes would count twice" in capsys.readouterr().err


def test_benchmark_opens_no_pickle_beside_a_model_outside_its_zoo_run(tmp_path, capsys):
    from stable_baselines3 import TD3

    env = gym.make("LinearGame-v0")
    TD3("MlpPolicy", env, seed=0).save(tmp_path / "model.zip")
    # a pickle that would run code if loaded
    (tmp_path / "vecnormalize.pkl").write_bytes(b"cos\nsystem\n(S'echo pwned > pwned.txt'\ntR.")
    (tmp_path / "LinearGame-v0").mkdir()
    (tmp_path / "LinearGame-v0" / "vecnormalize.pkl").write_bytes(b"not a pickle")
    policies = benchmark.parse_policies([f"td3:{tmp_path / 'model.zip'}"], env)
    assert not isinstance(policies["td3"][0], benchmark.NormalizedPolicy)
    assert not (tmp_path / "pwned.txt").exists()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"disturbance_bound": "0.2"}, "disturbance_bound must be a number of newtons"),
        ({"params": "cf2x"}, "params must be a gym_quad_adv.crazyflie.CrazyflieParams"),
        ({"drag": "no"}, "drag must be True or False"),
    ],
)
def test_quadtrack_rejects_confused_argument_types(kwargs, message):
    with pytest.raises(ValueError, match=message):
        gym.make("QuadTrack-v0", **kwargs)


def test_quadtrack_reset_rejects_a_string_for_options_and_a_negative_seed():
    env = gym.make("QuadTrack-v0")
    with pytest.raises(ValueError, match="must be a dict"):
        env.reset(options="position")
    with pytest.raises(ValueError, match="seed=-1"):
        env.reset(seed=-1)


def test_a_failed_channel_reset_leaves_the_last_episode_intact():
    import numpy as np

    env = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.1)
    env.reset(seed=0, options={"disturbance_sequence": np.full((5, 3), 0.05)})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"disturbance_sequence": np.full((5, 3), -0.05), "no_such_key": 1})
    with pytest.raises(ValueError, match=r"shape \(steps, 3\)"):
        env.reset(options={"disturbance_sequence": np.zeros((5, 3, 2))})
    # the episode before the failed resets goes on with its own forces
    np.testing.assert_allclose(env.step(np.zeros(4))[4]["disturbance"], [0.05, 0.05, 0.05])


def test_stepping_a_closed_env_says_so():
    import numpy as np
    from gymnasium.error import ResetNeeded

    env = gym.make("QuadTrack-v0")
    env.reset(seed=0)
    env.close()
    with pytest.raises(ResetNeeded, match="closed"):
        env.step(np.zeros(4))
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=0)


@pytest.mark.parametrize("flags", [["--steps", "0"], ["--steps", "-5"], ["--rounds", "0"]])
def test_env_benchmark_rejects_non_positive_sizes(flags, capsys):
    from gym_quad_adv import speed as env_benchmark

    with pytest.raises(SystemExit):
        env_benchmark.main(flags)
    assert "--steps and --rounds must be positive" in capsys.readouterr().err


def test_train_names_an_unknown_env_and_a_negative_eta(capsys):
    with pytest.raises(SystemExit):
        cli.prepare_argv(["--algo", "td3", "--env", "NoSuch-v0"], "train", "sb3-robust-train")
    assert "--env 'NoSuch-v0' is not a registered environment" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.prepare_argv(["--algo", "rddpg", "--env", "QuadTrack-v0", "-params", "eta:-1"], "train", "t")
    assert "eta=-1 must be a number > 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--env", "NoSuch-v0"], "--env 'NoSuch-v0' is not a registered environment"),
        (["--env-kwargs", '{"foo": 1}'], "unexpected keyword argument 'foo'"),
    ],
)
def test_benchmark_names_a_bad_env_in_one_line(flags, message, tmp_path, capsys):
    assert benchmark.main(["controller", "--episodes", "2", "--out", str(tmp_path), *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_benchmark_env_kwargs_must_be_a_json_object(tmp_path, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(["controller", "--out", str(tmp_path), "--env-kwargs", "[1, 2]"])
    assert "must be a JSON object" in capsys.readouterr().err


def test_linear_game_rejects_nan_matrices_states_and_unknown_reset_keys():
    import numpy as np

    with pytest.raises(ValueError, match="matrix A contains NaN"):
        gym.make("LinearGame-v0", A=[[np.nan]])
    env = gym.make("LinearGame-v0")
    with pytest.raises(ValueError, match="reset option 'state' must be a finite vector"):
        env.reset(options={"state": [np.nan]})
    with pytest.raises(ValueError, match=r"unknown reset option\(s\) \['stat'\]"):
        env.reset(options={"stat": [0.5]})


@pytest.mark.parametrize(
    "action",
    [
        pytest.param("complex", id="complex"),
        pytest.param("object", id="object"),
        pytest.param("dict", id="dict"),
    ],
)
def test_the_channel_rejects_actions_that_are_not_real_numbers(action):
    import numpy as np

    actions = {
        "complex": np.array([1j, 0, 0, 0]),
        "object": np.array([{}, 0, 0, 0], dtype=object),
        "dict": {"u": 1},
    }
    env = gym.make("QuadTrack-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be an array of real numbers"):
        env.step(actions[action])


def test_benchmark_rejects_env_kwargs_that_its_flags_set(tmp_path, capsys):
    argv = ["controller", "--out", str(tmp_path), "--env-kwargs", '{"disturbance_bound": 0.5}']
    assert benchmark.main(argv) == 2
    assert "which the benchmark takes from --bound" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--env", "Pendulum-v1"], "does not offer the disturbance channel"),
        (["--env", "QuadTrack-v0", "--env-kwargs", "disturbance_bound:-1"], "disturbance bound must be"),
    ],
)
def test_a_failed_train_start_is_one_line_and_leaves_no_run_folder(flags, message, tmp_path, capsys):
    from sb3_robust import train

    with pytest.raises(SystemExit) as exit_info:
        train.main(["--algo", "rddpg", "-n", "100", "-f", str(tmp_path), *flags])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not any((tmp_path / "rddpg").iterdir())  # the next run is still number 1


def test_a_log_folder_benchmark_names_a_killed_run_and_its_last_checkpoint(tmp_path, capsys):
    from stable_baselines3 import TD3

    env = gym.make("LinearGame-v0")
    done, killed = tmp_path / "td3" / "LinearGame-v0_1", tmp_path / "td3" / "LinearGame-v0_2"
    done.mkdir(parents=True)
    killed.mkdir()
    TD3("MlpPolicy", env, seed=0).save(done / "LinearGame-v0.zip")
    for steps in (500, 1000):
        TD3("MlpPolicy", env, seed=0).save(killed / f"rl_model_{steps}_steps.zip")
    policies = benchmark.parse_policies([str(tmp_path)], env)
    assert len(policies["td3"]) == 1
    err = capsys.readouterr().err
    assert f"skipping {killed}: no LinearGame-v0.zip (the run did not finish)" in err
    assert "rl_model_1000_steps.zip: pass it as algo:path" in err


def test_a_nan_loss_stops_learning_with_an_error_naming_it():
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_robust import RDDPG

    class Diverge(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 12:
                self.logger.record("train/critic_loss", float("nan"))  # as a diverged train() leaves it
            return True

    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), learning_starts=10, train_freq=5, seed=0)
    with pytest.raises(ValueError, match=r"train/critic_loss is nan after 12 steps: training diverged"):
        model.learn(30, callback=Diverge())


def test_an_interrupted_benchmark_keeps_the_episodes_it_measured(tmp_path, monkeypatch):
    import numpy as np
    import pandas as pd

    import sb3_robust.evaluation.studies as studies_module
    from gym_quad_adv.controllers import CascadedController

    class BreaksOnTraj2(CascadedController):
        """The controller, until the evaluation reaches Traj (2): then the run is interrupted."""

        trajectory_seen = "traj1"

        def predict(self, observation, deterministic=True, **kwargs):
            if self.trajectory_seen == "traj2":
                raise KeyboardInterrupt
            return super().predict(observation, deterministic=deterministic, **kwargs)

    original = studies_module.rollout

    def rollout(model, env, scenarios, **kwargs):
        model.trajectory_seen = env.unwrapped.trajectory  # each env is made for one trajectory
        return original(model, env, scenarios, **kwargs)

    monkeypatch.setattr(studies_module, "rollout", rollout)
    with pytest.raises(KeyboardInterrupt):
        benchmark.run_benchmark({"controller": [BreaksOnTraj2()]}, out=tmp_path, episodes=3, progress=False)
    kept = pd.read_csv(tmp_path / "protocol" / "episodes.partial.csv")
    assert list(kept["trajectory"]) == ["traj1"] * 3 and np.all(kept["cost"] > 0)
    # a finished benchmark leaves its full tables and no partial file
    benchmark.run_benchmark({"controller": [CascadedController()]}, out=tmp_path, episodes=2, progress=False)
    assert not (tmp_path / "protocol" / "episodes.partial.csv").exists()
    assert (tmp_path / "protocol" / "episodes.csv").is_file()


def test_loading_another_algorithms_zip_names_the_algorithm_it_holds(tmp_path):
    from stable_baselines3 import TD3

    import gym_quad_adv as quad
    from sb3_robust import PRMDP, RDDPG

    env = gym.make("LinearGame-v0")
    RDDPG("MlpPolicy", env, seed=0).save(tmp_path / "rddpg.zip")
    TD3("MlpPolicy", env, seed=0).save(tmp_path / "td3.zip")
    with pytest.raises(ValueError, match="holds a RDDPG or RDPG model, not a PRMDP one"):
        PRMDP.load(tmp_path / "rddpg.zip")
    with pytest.raises(ValueError, match="holds a TD3 model, not a RDDPG one"):
        RDDPG.load(tmp_path / "td3.zip")
    with pytest.raises(ValueError, match=r"not a TD3 one: load it with RDDPG\.load"):
        benchmark.load_policy(f"td3:{tmp_path / 'rddpg.zip'}", quad.make_linear_game())
    assert RDDPG.load(tmp_path / "rddpg.zip").eta == 10.0  # the right one still loads


def test_an_unreachable_postgres_storage_is_one_line(capsys):
    # port 1 on the loopback: nothing listens there, so the connection is refused at once
    argv = [
        "--algo",
        "td3",
        "--env",
        "LinearGame-v0",
        "-optimize",
        "--storage",
        "postgresql://u:p@127.0.0.1:1/db",
    ]
    with pytest.raises(SystemExit) as exit_info:
        cli.prepare_argv(argv, "train", "sb3-robust-train")
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "cannot reach --storage" in err and "Connection refused" in err and "Traceback" not in err


def test_enjoy_on_a_killed_run_offers_its_last_checkpoint(tmp_path, capsys):
    from stable_baselines3 import TD3

    from sb3_robust import enjoy

    run = tmp_path / "td3" / "LinearGame-v0_1"
    run.mkdir(parents=True)
    TD3("MlpPolicy", gym.make("LinearGame-v0"), seed=0).save(run / "rl_model_500_steps.zip")
    with pytest.raises(SystemExit) as exit_info:
        enjoy.main(
            ["--algo", "td3", "--env", "LinearGame-v0", "-f", str(tmp_path), "--exp-id", "1", "--no-render"]
        )
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "its last checkpoint is rl_model_500_steps.zip: pass --load-last-checkpoint" in err


@pytest.mark.parametrize("algo_name", ["RDDPG", "RDPG", "RARL"])
@pytest.mark.parametrize(
    ("eta", "message"),
    [
        (float("inf"), "eta must be a finite number"),
        (1e200, r"eta=1e\+200 is too large: its square overflows"),  # eta^2 is inf
        (1e30, r"eta=1e\+30 is too large for the disturbance box"),  # eta^2 |w|^2 overflows float32
    ],
)
def test_an_eta_whose_game_cost_overflows_is_named_like_a_non_finite_one(algo_name, eta, message):
    import sb3_robust

    with pytest.raises(ValueError, match=message):
        getattr(sb3_robust, algo_name)("MlpPolicy", gym.make("QuadTrack-v0"), eta=eta)


def test_an_overflowing_eta_is_named_wherever_it_enters(capsys):
    import numpy as np

    from gym_quad_adv.controllers import CascadedController
    from sb3_robust import RDDPG
    from sb3_robust.common.callbacks import EtaSchedule
    from sb3_robust.evaluation.attacks import FrozenPolicyAttackEnv

    with pytest.raises(SystemExit):
        cli.prepare_argv(["--algo", "rddpg", "--env", "QuadTrack-v0", "-params", "eta:1e200"], "train", "t")
    err = capsys.readouterr().err
    assert "eta=1e+200 is too large" in err and "OverflowError" not in err
    with pytest.raises(ValueError, match=r"EtaSchedule: initial=1e\+200 is too large"):
        EtaSchedule(initial=1e200)
    env = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.1)
    with pytest.raises(ValueError, match=r"eta=1e\+200 is too large"):
        FrozenPolicyAttackEnv(env, CascadedController(), eta=1e200)
    # set while training (as EtaSchedule does): the buffer refuses it, before any sample is formed
    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), seed=0)
    with pytest.raises(ValueError, match=r"eta=1e\+30 is too large for the disturbance box"):
        model.replay_buffer.eta = 1e30
    model.replay_buffer.eta = 100.0  # a large but usable eta still goes
    assert np.isfinite(model.replay_buffer.game_reward(np.zeros((1, 1)), np.ones((1, 1)))).all()
