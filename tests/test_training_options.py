"""The training-side options of QuadTrack-v0 (gym_quad_adv.training) and the in-training evaluation."""

import csv

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from gym_quad_adv.training import DisturbanceRamp, FlightReward


def _flown_step(env, action):
    _obs, reward, terminated, _truncated, info = env.step(action)
    return reward, terminated, info


def test_flight_reward_while_flying_matches_the_hand_computed_formula():
    env = FlightReward(
        gym.make("QuadTrack-v0", trajectory="hover"),
        bonus=2.0,
        cost_scale=0.5,
        position_weight=2.0,
        shape="linear",
    )
    env.reset(seed=0, options={"position": [0.1, -0.2, 1.3], "velocity": [0, 0, 0], "attitude": [0, 0, 0]})
    reward, terminated, info = _flown_step(env, np.zeros(4))
    assert not terminated and not info["failure"]
    e = np.asarray(info["target_position"]) - np.asarray(info["position"])
    # the running cost alpha |e_p|^2 + beta |e_v|^2 + eps |rpy|^2 with the paper's 10, 1, 1
    assert info["cost_penalty"] == 0.0
    expected = 2.0 - 0.5 * info["cost_user"] - 2.0 * float(e @ e)
    assert reward == pytest.approx(expected, rel=1e-12)
    # the position error is (0, 0, 1) - p, about (-0.1, 0.2, -0.3): |e|^2 about 0.14
    assert float(e @ e) == pytest.approx(0.14, abs=0.01)
    assert 0.0 < reward < 2.0


def test_exp_flight_reward_lies_between_the_bonus_and_one_above_it():
    env = FlightReward(gym.make("QuadTrack-v0", trajectory="hover"), bonus=0.5, cost_scale=1.0)
    env.reset(seed=0, options={"position": [0.1, -0.2, 1.3], "velocity": [0, 0, 0], "attitude": [0, 0, 0]})
    reward, _, info = _flown_step(env, np.zeros(4))
    assert reward == pytest.approx(0.5 + np.exp(-info["cost_user"]), rel=1e-12)
    # |e_p|^2 about 0.14 gives c_user about 1.4 (alpha = 10): the reward is about 0.5 + exp(-1.4)
    assert 0.5 + np.exp(-1.6) < reward < 0.5 + np.exp(-1.2)
    env.reset(seed=0, options={"position": [0, 0, 1], "velocity": [0, 0, 0], "attitude": [0, 0, 0]})
    reward, _, _ = _flown_step(env, np.zeros(4))  # at the target: nearly the full 1.5
    assert 1.45 < reward <= 1.5


def test_flight_reward_is_zero_on_the_failing_step():
    env = FlightReward(gym.make("QuadTrack-v0", trajectory="hover", max_position_error=1.0))
    env.reset(seed=0, options={"position": [0.0, 0.0, 1.99], "velocity": [0, 0, 3.0]})
    reward, terminated, info = _flown_step(env, np.zeros(4))  # 1 m above the target within 0.05 s
    assert terminated and info["failure"] and info["cost_penalty"] == 1000.0
    assert reward == 0.0


def test_flight_reward_rejects_bad_weights():
    base = gym.make("QuadTrack-v0")
    for kwargs in ({"bonus": float("nan")}, {"cost_scale": -1.0}, {"position_weight": "2"}, {"shape": "log"}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            FlightReward(base, **kwargs)


def test_disturbance_ramp_scales_only_the_adversary_force():
    env = DisturbanceRamp(gym.make("QuadTrack-v0", disturbance_bound=0.1), start=2, length=4)
    env.reset(seed=0)
    joint = np.array([0, 0, 0, 0, 0.1, -0.1, 0.05])
    applied = [env.step(joint)[4]["disturbance"] for _ in range(8)]
    scales = [0, 0, 0, 0.25, 0.5, 0.75, 1, 1]
    for w, k in zip(applied, scales, strict=True):
        np.testing.assert_allclose(w, k * joint[4:], atol=1e-7)
    # a plain u lets the env's own model act, unscaled
    plain = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.1)
    ramped = DisturbanceRamp(gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.1), start=10)
    plain.reset(seed=0)
    ramped.reset(seed=0)
    w = ramped.step(np.zeros(4))[4]["disturbance"]
    np.testing.assert_array_equal(w, plain.step(np.zeros(4))[4]["disturbance"])
    assert np.abs(w).max() > 0


def test_disturbance_ramp_keeps_a_nan_visible():
    env = DisturbanceRamp(gym.make("QuadTrack-v0"), start=5)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0, 0, 0, 0, np.nan, 0, 0]))


def test_disturbance_ramp_rejects_bad_steps():
    with pytest.raises(ValueError, match="length"):
        DisturbanceRamp(gym.make("QuadTrack-v0"), length=-1)


def _curve(tmp_path, asynchronous: bool) -> list[dict[str, str]]:
    from stable_baselines3 import TD3

    from sb3_robust.evaluation.callbacks import PaperEvalCallback

    env = FlightReward(gym.make("QuadTrack-v0", max_position_error=1.0))
    callback = PaperEvalCallback(
        eval_freq=100, n_episodes=2, log_path=str(tmp_path), verbose=0, asynchronous=asynchronous
    )
    model = TD3("MlpPolicy", env, learning_starts=50, train_freq=10, policy_kwargs={"net_arch": [8]}, seed=0)
    model.learn(200, callback=callback)
    with (tmp_path / "evaluations.csv").open() as f:
        return list(csv.DictReader(f))


def test_paper_eval_callback_writes_the_curve_and_the_best_model(tmp_path):
    from stable_baselines3 import TD3

    from sb3_robust.evaluation.callbacks import CURVE_COLUMNS

    rows = _curve(tmp_path, asynchronous=False)
    assert tuple(rows[0]) == CURVE_COLUMNS
    # steps 100 and 200, each nominal and +-0.2 N on both trajectories; the end does not repeat 200
    assert [int(r["steps"]) for r in rows] == [100] * 4 + [200] * 4
    assert {(r["bound"], r["trajectory"]) for r in rows} == {
        (b, t) for b in ("0.0", "0.2") for t in ("traj1", "traj2")
    }
    # the untrained policy fails: the cost holds the paper's penalty of 1000
    assert all(float(r["mean_cost"]) > 1000 and float(r["failure_rate"]) == 1.0 for r in rows)
    assert (tmp_path / "best_model.zip").is_file()
    assert TD3.load(tmp_path / "best_model.zip").observation_space.shape == (52,)


def test_an_asynchronous_evaluation_writes_the_same_curve_from_checkpoints(tmp_path):
    """The worker flies the saved checkpoint of each step: the same model and episodes, the same rows."""
    ignore = ("seconds", "wall_seconds")
    at_once = [{k: v for k, v in r.items() if k not in ignore} for r in _curve(tmp_path / "sync", False)]
    beside = [{k: v for k, v in r.items() if k not in ignore} for r in _curve(tmp_path / "async", True)]
    assert beside == at_once
    assert sorted(p.name for p in (tmp_path / "async" / "checkpoints").iterdir()) == [
        "paper_eval_100_steps.zip",
        "paper_eval_200_steps.zip",
    ]
    assert (tmp_path / "async" / "best_model.zip").is_file()


def test_eta_schedule_is_geometric_and_relabels_through_the_buffer():
    from sb3_robust import RDDPG
    from sb3_robust.common.callbacks import EtaSchedule

    schedule = EtaSchedule(initial=100.0, start=10, length=20, final=10.0)
    assert schedule.value(0) == schedule.value(10) == 100.0
    assert schedule.value(20) == pytest.approx(np.sqrt(100.0 * 10.0))  # halfway in log eta
    assert schedule.value(30) == schedule.value(1000) == pytest.approx(10.0)

    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), eta=1.5, learning_starts=5, seed=0)
    callback = EtaSchedule(initial=4.0, start=0, length=40)  # final: the model's eta, 1.5
    model.learn(20, callback=callback)
    expected = float(np.exp(0.5 * np.log(4.0) + 0.5 * np.log(1.5)))
    assert model.eta == pytest.approx(expected, rel=1e-6)
    assert model.replay_buffer.eta == model.eta
    # the game reward is formed at sample time with the current eta: r + eta^2 |w|^2
    r, w = np.array([[-1.0]]), np.array([[0.5]])
    assert model.replay_buffer.game_reward(r, w)[0, 0] == pytest.approx(-1.0 + expected**2 * 0.25)


def test_eta_schedule_rejects_bad_values_and_one_player_models():
    from stable_baselines3 import TD3

    from sb3_robust.common.callbacks import EtaSchedule

    with pytest.raises(ValueError, match="initial"):
        EtaSchedule(initial=0.0)
    with pytest.raises(ValueError, match="length"):
        EtaSchedule(length=-3)
    with pytest.raises(ValueError, match="two-player"):
        TD3("MlpPolicy", gym.make("LinearGame-v0")).learn(5, callback=EtaSchedule())


def test_ship_copies_the_best_model_and_what_loading_needs(tmp_path):
    from stable_baselines3 import TD3

    from sb3_robust.zoo.ship import ship_run

    run = tmp_path / "logs" / "td3" / "QuadTrack-v0_3"
    (run / "QuadTrack-v0").mkdir(parents=True)
    env = gym.make("QuadTrack-v0")
    best, last = TD3("MlpPolicy", env, seed=1), TD3("MlpPolicy", env, seed=2)
    best.save(run / "best_model.zip")
    last.save(run / "QuadTrack-v0.zip")
    (run / "QuadTrack-v0" / "config.yml").write_text("{}\n")
    (run / "QuadTrack-v0" / "args.yml").write_text("seed: 7\n")
    (run / "evaluations.csv").write_text("steps\n")
    dest = ship_run(run, tmp_path / "shipped")
    assert dest == tmp_path / "shipped" / "td3" / "QuadTrack-v0_7"  # named by the seed, not the run number
    shipped = TD3.load(dest / "QuadTrack-v0.zip")
    obs = np.zeros((1, 52), dtype=np.float32)
    np.testing.assert_array_equal(shipped.predict(obs)[0], best.predict(obs)[0])
    assert (dest / "last_model.zip").is_file() and (dest / "evaluations.csv").is_file()
    assert (dest / "QuadTrack-v0" / "config.yml").is_file()
    # the game's choice: the model of the last step ships, not the best checkpoint
    final_dest = ship_run(run, tmp_path / "final", model="final")
    final = TD3.load(final_dest / "QuadTrack-v0.zip")
    np.testing.assert_array_equal(final.predict(obs)[0], last.predict(obs)[0])
    assert not (final_dest / "last_model.zip").exists()  # it would be the same model twice
    with pytest.raises(ValueError, match="choose one of"):
        ship_run(run, tmp_path / "other", model="latest")
    (run / "QuadTrack-v0.zip").unlink()
    with pytest.raises(FileNotFoundError, match="did not finish"):
        ship_run(run, tmp_path / "shipped")


def test_freeze_adversary_holds_the_adversary_then_lets_it_learn(tmp_path):
    import torch as th

    from sb3_robust import RDDPG
    from sb3_robust.common.callbacks import FreezeAdversary

    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), learning_starts=10, train_freq=1, seed=0)
    start = [p.detach().clone() for p in model.adversary.parameters()]
    user = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(30, callback=FreezeAdversary(until=40, idle_start=False))
    assert all(th.equal(a, b) for a, b in zip(start, model.adversary.parameters(), strict=True))
    assert not all(th.equal(a, b) for a, b in zip(user, model.actor.parameters(), strict=True))
    model.save(tmp_path / "frozen.zip")  # the wrapped schedule pickles with the model
    model.learn(40, callback=FreezeAdversary(until=0), reset_num_timesteps=False)
    assert not all(th.equal(a, b) for a, b in zip(start, model.adversary.parameters(), strict=True))


def test_freeze_adversary_starts_the_adversary_idle():
    from sb3_robust import RDDPG
    from sb3_robust.common.callbacks import FreezeAdversary

    env = gym.make("QuadTrack-v0")
    model = RDDPG("MlpPolicy", env, learning_starts=10, train_freq=5, seed=0)
    obs = np.stack([env.reset(seed=i)[0] for i in range(8)])
    assert np.abs(model.predict_disturbance(obs)).max() > 1e-4  # a fresh network pushes
    model.learn(20, callback=FreezeAdversary(until=100))
    np.testing.assert_array_equal(model.predict_disturbance(obs), 0.0)  # mu(x) = 0 while frozen


def test_learning_curves_read_every_run_and_draw_one_band_per_algorithm(tmp_path):
    from sb3_robust.evaluation.curves import load_curves, plot_learning_curves

    for algo, seed, cost in (("td3", 1, 100.0), ("td3", 2, 300.0), ("rddpg", 1, 200.0)):
        run = tmp_path / algo / f"QuadTrack-v0_{seed}"
        run.mkdir(parents=True)
        rows = ["steps,seconds,bound,trajectory,mean_cost,median_cost,failure_rate"]
        for step in (1000, 2000):
            for bound in (0.0, 0.2):
                for trajectory in ("traj1", "traj2"):
                    rows.append(f"{step},{step / 100},{bound},{trajectory},{cost * (1 + bound)},{cost},0.0")
        (run / "evaluations.csv").write_text("\n".join(rows) + "\n")
    curves = load_curves([tmp_path])
    assert sorted(curves.groupby(["algo", "seed"]).groups) == [("rddpg", 1), ("td3", 1), ("td3", 2)]
    (path,) = plot_learning_curves(curves, tmp_path / "curves", references={0.0: 10.0, 0.2: 100.0})
    assert path.suffix == ".png" and path.stat().st_size > 10_000
    with pytest.raises(ValueError, match=r"no evaluations\.csv"):
        load_curves([tmp_path / "empty"])


def test_paper_eval_callback_evaluates_on_the_drone_its_env_kwargs_name():
    """``env_kwargs`` reach the evaluation env: the plain controller flies the paper's env, and fails with
    the Crazyflie's rotor lag, which the controller with the gains for rotor lag flies."""
    from gym_quad_adv.controllers import CascadedController, ControllerGains
    from sb3_robust.evaluation.callbacks import PaperEvalCallback, _evaluate

    lag = {"rotor_time_constants": (0.0555, 0.2494)}
    callback = PaperEvalCallback(env_kwargs=lag, bounds=(0.0,), trajectories=("traj1",), n_episodes=2)
    assert callback.env_kwargs == lag

    def failure_rate(policy, env_kwargs=None) -> float:
        (row,) = _evaluate(policy, "QuadTrack-v0", (0.0,), ("traj1",), 2, 1000, env_kwargs)
        return row["failure_rate"]

    assert failure_rate(CascadedController()) == 0.0
    assert failure_rate(CascadedController(), lag) == 1.0
    assert failure_rate(CascadedController(ControllerGains.for_rotor_lag()), lag) == 0.0
