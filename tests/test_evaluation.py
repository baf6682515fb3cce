"""The evaluation protocol: its numbers against independent recomputations, on LinearGame-v0."""

from __future__ import annotations

import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import scipy.linalg
import scipy.stats
from gymnasium.wrappers import TimeLimit

import gym_quad_adv  # noqa: F401  (registers the env ids)
from gym_quad_adv.linear_game import LinearGameEnv
from gym_quad_adv.wrappers import DisturbanceChannel
from sb3_robust import benchmark
from sb3_robust.evaluation import (
    FrozenPolicyAttackEnv,
    compare,
    draw_scenarios,
    env_factory,
    evaluate,
    hinf_norm,
    l2_gain,
    measure_l2_gain,
    rollout,
    seed_summary,
    sinusoid_sweep,
    summarize,
    train_attacker,
)

K_LQR = -0.657  # the plain LQR gain of the default game (see gym_quad_adv.linear_game)


class Linear:
    """u = K x, with SB3's predict signature."""

    def __init__(self, K) -> None:
        self.K = np.atleast_2d(np.asarray(K, dtype=np.float64))

    def predict(self, obs, deterministic=True):
        return self.K @ np.asarray(obs, dtype=np.float64), None


class FailingGame(LinearGameEnv):
    """The default game, terminated once |x| exceeds 3 (to exercise the failure flag)."""

    def step(self, action):
        obs, reward, _, truncated, info = super().step(action)
        return obs, reward, bool(abs(self.state[0]) > 3.0), truncated, info


def failing_env(bound: float) -> gym.Env:
    return TimeLimit(DisturbanceChannel(FailingGame(), "none", bound), max_episode_steps=60)


def simulate(x0: float, K: float, w: np.ndarray, limit: float | None = None):
    """Independent closed-loop simulation of the default game: (total cost, failed, steps)."""
    a, b, d, q, r, u_max, clip = 1.05, 1.0, 1.0, 1.0, 1.0, 5.0, 100.0
    x, total = float(x0), 0.0
    for k, wk in enumerate(w):
        u = float(np.clip(K * np.float32(x), -u_max, u_max))
        total += q * x * x + r * u * u
        x = float(np.clip(a * x + b * u + d * wk, -clip, clip))
        if limit is not None and abs(x) > limit:
            return total, True, k + 1
    return total, False, len(w)


def test_protocol_numbers_equal_an_independent_recomputation():
    env = gym.make("LinearGame-v0", disturbance_bound=0.3)
    scenarios = draw_scenarios(6, 100, dim=1, bound=0.3, seed=11)
    res = rollout(Linear([[K_LQR]]), env, scenarios, record=range(6))
    for i in range(6):
        x0 = env.reset(seed=int(scenarios.reset_seeds[i]))[0][0]
        total, failed, steps = simulate(x0, K_LQR, scenarios.disturbances[i, :, 0])
        assert res.cost[i] == pytest.approx(total, rel=1e-5)
        assert (res.failed[i], res.length[i]) == (failed, steps)
        # and from the env's own per-step cost terms
        infos = res.records[i].infos
        assert res.cost[i] == pytest.approx(sum(f["cost_state"] + f["cost_action"] for f in infos), rel=1e-12)
    table, _ = evaluate(
        {"lqr": [Linear([[K_LQR]])]},
        env_factory("LinearGame-v0"),
        n_episodes=6,
        bound=0.3,
        seed=11,
        progress=False,
    )
    row = summarize(table).iloc[0]
    assert row["mean"] == pytest.approx(np.mean(res.cost)) and row["median"] == pytest.approx(
        np.median(res.cost)
    )
    assert row["std"] == pytest.approx(np.std(res.cost, ddof=1)) and row["failure_rate"] == 0.0
    assert row["ci_low"] < row["mean"] < row["ci_high"]


def test_failure_flag_and_rate_match_the_episodes_that_left_the_box():
    scenarios = draw_scenarios(12, 60, dim=1, bound=0.2, seed=3)
    env = failing_env(0.2)
    zero = lambda obs: np.zeros(1)  # noqa: E731  (a callable policy works too)
    res = rollout(zero, env, scenarios)
    expected = []
    for i in range(12):
        x0 = env.reset(seed=int(scenarios.reset_seeds[i]))[0][0]
        total, failed, steps = simulate(x0, 0.0, scenarios.disturbances[i, :, 0], limit=3.0)
        assert res.cost[i] == pytest.approx(total, rel=1e-5) and res.length[i] == steps
        expected.append(failed)
    assert res.failed.tolist() == expected and 0 < sum(expected) < 12  # both outcomes occur
    table, _ = evaluate(
        {"zero": [zero]},
        lambda traj, bound: failing_env(bound),
        n_episodes=12,
        bound=0.2,
        seed=3,
        horizon=60,
        progress=False,
    )
    assert summarize(table).iloc[0]["failure_rate"] == pytest.approx(np.mean(expected))


def test_common_random_numbers_two_policies_see_the_same_starts_and_forces():
    env = gym.make("LinearGame-v0", disturbance_bound=0.5)
    scenarios = draw_scenarios(4, 100, dim=1, bound=0.5, seed=5)
    a = rollout(Linear([[K_LQR]]), env, scenarios, record=range(4))
    b = rollout(Linear([[-1.0]]), env, scenarios, record=range(4))
    for i in range(4):
        np.testing.assert_array_equal(a.records[i].observations[0], b.records[i].observations[0])
        np.testing.assert_array_equal(a.records[i].disturbances, b.records[i].disturbances)
        np.testing.assert_array_equal(a.records[i].disturbances, scenarios.disturbances[i])
    assert not np.allclose(a.cost, b.cost)  # the policies differ, the draws do not
    again = draw_scenarios(4, 100, dim=1, bound=0.5, seed=5)
    np.testing.assert_array_equal(again.disturbances, scenarios.disturbances)
    other = draw_scenarios(4, 100, dim=1, bound=0.5, seed=6)
    assert not np.array_equal(other.reset_seeds, scenarios.reset_seeds)
    # the same seed at another bound: proportional uniform forces (common numbers across a sweep)
    np.testing.assert_allclose(
        draw_scenarios(4, 100, dim=1, bound=0.1, seed=5).disturbances, scenarios.disturbances / 5
    )


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_result_files_are_byte_identical_for_the_same_seed(tmp_path):
    policies = {"lqr": Linear([[K_LQR]]), "strong": Linear([[-1.0]])}
    kwargs = {
        "env_id": "LinearGame-v0",
        "trajectories": (None,),
        "episodes": 5,
        "bound": 0.3,
        "studies_to_run": ("sweep", "nominal"),
        "sweep_bounds": (0.0, 0.3),
        "progress": False,
    }
    benchmark.run_benchmark(policies, out=tmp_path / "a", seed=1, **kwargs)
    benchmark.run_benchmark(policies, out=tmp_path / "b", seed=1, **kwargs)
    benchmark.run_benchmark(policies, out=tmp_path / "c", seed=2, **kwargs)
    a, b, c = (_digest(tmp_path / name) for name in "abc")
    assert {
        "protocol/episodes.csv",
        "protocol/summary.json",
        "protocol/costs.png",
        "protocol/costs.svg",
        "sweep/curve.svg",
        "protocol/table.md",
        "report.md",
    } <= set(a)
    assert a == b
    assert a["protocol/episodes.csv"] != c["protocol/episodes.csv"]
    svg = (tmp_path / "a" / "protocol" / "costs.svg").read_text()
    assert "<dc:date>" not in svg


def resonant_game():
    """A lightly damped 2-state loop with one input channel: the gain peaks at a non-zero frequency."""
    theta = 0.5
    A = 0.97 * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    B = np.array([[0.0], [1.0]])
    D = np.array([[1.0], [0.0]])
    K = np.array([[0.0, -0.05]])
    return A, B, D, np.eye(2), np.eye(1), K


def test_l2_gain_of_a_linear_loop_equals_its_hinf_norm():
    A, B, D, Q, R, K = resonant_game()
    A_cl = A + B @ K
    C = scipy.linalg.sqrtm(Q + K.T @ R @ K).real  # ||z||^2 = x'Qx + u'Ru = ||C x||^2
    # independent: sup over a fine frequency grid of |T(e^{jw})|, T = C (zI - A_cl)^{-1} D
    omegas = np.linspace(0.0, np.pi, 20001)
    mags = np.array(
        [np.linalg.norm(C @ np.linalg.solve(np.exp(1j * w) * np.eye(2) - A_cl, D)) for w in omegas]
    )
    peak, w_peak = mags.max(), omegas[mags.argmax()]
    assert hinf_norm(A_cl, D, C)[0] == pytest.approx(peak, rel=1e-6)
    assert peak > 5 * mags[0]  # resonant: the peak is not at DC

    env = gym.make("LinearGame-v0", A=A, B=B, D=D, Q=Q, R=R, disturbance_bound=0.05, max_episode_steps=5000)
    policy, options = Linear(K), {"state": [0.0, 0.0]}
    f_peak = w_peak / (2 * np.pi)
    freqs = [0.0, 0.05, f_peak, 0.3]
    rows = sinusoid_sweep(
        policy, env, freqs, 0.05, dt=1.0, min_steps=600, transient=300, reset_options=options
    )
    for f, row in zip(freqs, rows, strict=True):
        expected = np.linalg.norm(C @ np.linalg.solve(np.exp(2j * np.pi * f) * np.eye(2) - A_cl, D))
        assert row["gain"] == pytest.approx(expected, rel=0.02), f
    coarse = sinusoid_sweep(
        policy,
        env,
        np.linspace(0.0, 0.5, 61),
        0.05,
        dt=1.0,
        min_steps=400,
        transient=300,
        reset_options=options,
    )
    assert max(r["gain"] for r in coarse) == pytest.approx(peak, rel=0.05)
    assert all(r["gain"] <= peak * 1.01 for r in coarse)  # never above the H-infinity norm
    # a feedback adversary (bang-bang on the next state's first component) from the equilibrium
    adversary = lambda obs: 0.05 * np.sign((A_cl @ np.asarray(obs, float))[:1] + 1e-12)  # noqa: E731
    res = measure_l2_gain(policy, env, adversary=adversary, horizon=2000, reset_options=options)
    assert 0.8 * peak < res["gain"] <= peak and res["steps"] == 2000 and not res["failed"]


def test_l2_gain_formula_and_its_errors():
    z = np.array([[3.0, 0.0], [0.0, 4.0]])
    assert l2_gain(z, np.array([1.0, 0.0])) == pytest.approx(5.0)
    with pytest.raises(ValueError, match="zero energy"):
        l2_gain(z, np.zeros(2))
    env = gym.make("LinearGame-v0", disturbance_bound=0.1)  # 100-step episodes
    with pytest.raises(ValueError, match="truncated"):
        sinusoid_sweep(Linear([[K_LQR]]), env, [0.1], 0.1, dt=1.0, min_steps=200, transient=10)


def test_fresh_attacker_raises_the_cost_over_random_forces_of_the_same_bound():
    bound = 0.5
    policy = Linear([[K_LQR]])
    env = gym.make("LinearGame-v0", disturbance_bound=bound)
    attack_env = FrozenPolicyAttackEnv(gym.make("LinearGame-v0", disturbance_bound=bound), policy)
    attack_env.reset(seed=0)
    _, reward, *_, info = attack_env.step(np.array([0.3], dtype=np.float32))
    assert reward == pytest.approx(info["cost_state"] + info["cost_action"])  # the attacker earns +c_user
    assert attack_env.action_space.high[0] == pytest.approx(bound)

    attacker = train_attacker(policy, gym.make("LinearGame-v0", disturbance_bound=bound), 800, seed=0)
    scenarios = draw_scenarios(8, 100, dim=1, bound=bound, seed=0)
    random = rollout(policy, env, scenarios)
    attacked = rollout(policy, env, scenarios, adversary=attacker, record=[0])
    assert np.all(np.abs(attacked.records[0].disturbances) <= bound + 1e-9)
    assert attacked.cost.mean() > 3.0 * random.cost.mean()  # measured: 6.6x


def test_seed_statistics_and_significance_against_hand_computed_cases():
    # per-episode costs: policy a's model 0 flies 10 five times, b's model 0 the same episodes 1, -2, 3, 4
    # and 5 higher; each model 1 flies its model 0's episodes 2 higher
    x = np.full(5, 10.0)
    y = x + np.array([1.0, -2.0, 3.0, 4.0, 5.0])
    costs = {("a", 0): x, ("a", 1): x + 2, ("b", 0): y, ("b", 1): y + 2}
    table = pd.DataFrame(
        [
            {"trajectory": "t", "policy": p, "model": m, "episode": e, "reset_seed": e, "cost": c,
             "failed": False, "length": 1}
            for (p, m), values in costs.items()
            for e, c in enumerate(values)
        ]
    )  # fmt: skip
    seeds = seed_summary(table).set_index("policy")
    assert seeds.loc["a", "mean_over_seeds"] == pytest.approx(11.0) and seeds.loc["a", "n_seeds"] == 2
    assert seeds.loc["b", "mean_over_seeds"] == pytest.approx(13.2)
    assert seeds.loc["a", "std_over_seeds"] == pytest.approx(np.sqrt(2.0))
    # Welch over the per-seed means (10, 12) and (12.2, 14.2): t = -2.2 / sqrt(2/2 + 2/2) on 2 degrees of
    # freedom (equal variances, two seeds each), where the two-sided p-value is 1 - |t| / sqrt(2 + t^2)
    test = compare(table).iloc[0]
    assert test["test"] == "welch_t_over_seeds"
    t = -2.2 / np.sqrt(2.0)
    assert test["statistic"] == pytest.approx(t) and test["p_value"] == pytest.approx(
        1 - abs(t) / np.sqrt(2 + t**2)
    )
    # one model each: Wilcoxon on the 5 paired episodes, differences -1, 2, -3, -4, -5. The positive ranks
    # sum to 2, and 3 of the 32 equally likely sign patterns reach a sum <= 2 ({}, {1}, {2}): p = 2 * 3/32
    single = compare(table[table["model"] == 0]).iloc[0]
    assert single["test"] == "wilcoxon_paired_episodes"
    assert single["statistic"] == 2.0 and single["p_value"] == pytest.approx(6 / 32)


def test_bad_inputs_give_clear_errors(tmp_path, capsys):
    env = gym.make("LinearGame-v0")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        benchmark.load_policy(str(tmp_path / "missing.zip"), env)
    assert (
        benchmark.main(
            [
                "td3:" + str(tmp_path / "missing.zip"),
                "--env",
                "LinearGame-v0",
                "--trajectories",
                "none",
                "--no-progress",
            ]
        )
        == 2
    )
    assert "does not exist" in capsys.readouterr().err

    from stable_baselines3 import TD3

    TD3("MlpPolicy", env, learning_starts=10).save(tmp_path / "td3.zip")
    assert benchmark.load_policy(str(tmp_path / "td3.zip"), env)[0].__class__ is TD3  # inferred from the zip
    other = gym.make("LinearGame-v0", A=np.eye(2) * 0.5, B=np.ones((2, 1)), D=np.ones((2, 1)), Q=np.eye(2))
    with pytest.raises(ValueError, match="trained for another env"):
        benchmark.load_policy(str(tmp_path / "td3.zip"), other)
    with pytest.raises(ValueError, match="unknown algorithm"):
        benchmark.load_policy("nope:" + str(tmp_path / "td3.zip"), env)

    policy = Linear([[K_LQR]])
    with pytest.raises(ValueError, match="unknown studies"):
        benchmark.run_benchmark(
            {"p": policy},
            out=tmp_path,
            env_id="LinearGame-v0",
            trajectories=(None,),
            studies_to_run=("bogus",),
        )
    with pytest.raises(ValueError, match=r"disturbance_bound=0\.5"):
        rollout(policy, gym.make("LinearGame-v0", disturbance_bound=0.1), draw_scenarios(1, 10, 1, bound=0.5))
    with pytest.raises(ValueError, match="components"):
        rollout(policy, env, draw_scenarios(1, 10, dim=3))
    with pytest.raises(ValueError, match="unknown disturbance model"):
        draw_scenarios(1, 10, 1, disturbance="hurricane")


def test_unknown_trajectory_is_a_clear_error(tmp_path):
    try:
        gym.make("QuadTrack-v0", trajectory="traj1").close()
    except Exception as err:  # pragma: no cover - QuadTrack-v0 not importable here
        pytest.skip(f"QuadTrack-v0 unavailable: {err}")
    with pytest.raises(ValueError, match="unknown trajectory"):
        benchmark.run_benchmark(
            {"zero": benchmark.ZeroPolicy(gym.spaces.Box(-1, 1, (4,)))},
            out=tmp_path,
            trajectories=("traj9",),
            episodes=1,
            progress=False,
        )


def test_zoo_log_folder_gives_one_model_per_seed_and_applies_vecnormalize(tmp_path):
    from stable_baselines3 import TD3
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    env = gym.make("LinearGame-v0")
    for run in (1, 2):
        folder = tmp_path / "logs" / "td3" / f"LinearGame-v0_{run}"
        folder.mkdir(parents=True)
        TD3("MlpPolicy", env, learning_starts=10, seed=run).save(folder / "LinearGame-v0.zip")
    vec = VecNormalize(DummyVecEnv([lambda: gym.make("LinearGame-v0")]))
    vec.obs_rms.mean[:], vec.obs_rms.var[:] = 2.0, 4.0
    (tmp_path / "logs" / "td3" / "LinearGame-v0_2" / "LinearGame-v0").mkdir()
    vec.save(tmp_path / "logs" / "td3" / "LinearGame-v0_2" / "LinearGame-v0" / "vecnormalize.pkl")
    (tmp_path / "logs" / "td3" / "LinearGame-v0_2" / "LinearGame-v0" / "config.yml").write_text("{}\n")
    policies = benchmark.parse_policies([str(tmp_path / "logs")], env)
    assert list(policies) == ["td3"] and len(policies["td3"]) == 2
    plain, normalized = policies["td3"]
    assert isinstance(normalized, benchmark.NormalizedPolicy) and not isinstance(
        plain, benchmark.NormalizedPolicy
    )
    obs = np.array([3.0], dtype=np.float32)
    expected = normalized.model.predict(
        np.array([(3.0 - 2.0) / np.sqrt(4.0 + 1e-8)], dtype=np.float32), deterministic=True
    )[0]
    np.testing.assert_allclose(normalized.predict(obs)[0], expected, rtol=1e-6)
    named = benchmark.parse_policies([f"mine={tmp_path / 'logs' / 'td3'}"], env)
    assert list(named) == ["mine"] and len(named["mine"]) == 2


def test_quadtrack_totals_equal_the_sum_of_the_cost_terms_and_forces_are_common():
    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance_bound=0.2, episode_steps=120)
    scenarios = draw_scenarios(3, 120, dim=3, bound=0.2, seed=4)
    zero = benchmark.ZeroPolicy(env.action_space)
    assert zero.predict(np.ones((5, 52)))[0].shape == (5, 4) and zero.predict(np.ones(52))[0].shape == (4,)
    tilt = lambda obs: np.array([0.1, -0.1, 0.1, -0.1])  # noqa: E731  (a yawing, otherwise hovering policy)
    a = rollout(zero, env, scenarios, record=range(3))
    b = rollout(tilt, env, scenarios, record=range(3))
    for i in range(3):
        infos = a.records[i].infos
        terms = sum(
            f["cost_position"] + f["cost_velocity"] + f["cost_angle"] + f["cost_penalty"] for f in infos
        )
        assert a.cost[i] == pytest.approx(terms, rel=1e-9)
        assert a.failed[i] == infos[-1]["failure"] and a.length[i] == len(infos)
        n = min(a.length[i], b.length[i])
        np.testing.assert_array_equal(a.records[i].observations[0], b.records[i].observations[0])
        np.testing.assert_array_equal(a.records[i].disturbances[:n], b.records[i].disturbances[:n])
        np.testing.assert_allclose(a.records[i].disturbances, scenarios.disturbances[i, : a.length[i]])
    assert not np.allclose(a.cost, b.cost)


def test_the_algorithm_is_inferred_from_the_zip_or_asked_for(tmp_path):
    import sb3_robust

    env = gym.make("LinearGame-v0")
    for name in ("RDDPG", "RDPG", "PRMDP"):
        getattr(sb3_robust, name)("MlpPolicy", env, learning_starts=10).save(tmp_path / f"{name}.zip")
    assert type(benchmark.load_policy(str(tmp_path / "RDDPG.zip"), env)[0]) is sb3_robust.RDDPG
    assert type(benchmark.load_policy(str(tmp_path / "RDPG.zip"), env)[0]) is sb3_robust.RDPG
    with pytest.raises(ValueError, match=r"could be any of \['nrmdp', 'prmdp'\]"):
        benchmark.load_policy(str(tmp_path / "PRMDP.zip"), env)
    assert type(benchmark.load_policy("prmdp:" + str(tmp_path / "PRMDP.zip"), env)[0]) is sb3_robust.PRMDP
    assert benchmark.parse_policies(["prmdp:" + str(tmp_path / "PRMDP.zip")], env).keys() == {"prmdp"}


@pytest.mark.parametrize("bound", [0.2, 0.35, 0.4])
def test_an_env_at_the_scenarios_bound_is_accepted_at_float32_precision(bound):
    """0.35 N is 0.34999999 in the float32 disturbance space: that is the same bound, not a smaller one."""
    from sb3_robust.evaluation.policy_specs import ZeroPolicy
    from sb3_robust.evaluation.protocol import draw_scenarios, rollout

    env = gym.make("QuadTrack-v0", disturbance="none", disturbance_bound=bound, trajectory="hover")
    scenarios = draw_scenarios(1, 5, bound=bound)
    assert rollout(ZeroPolicy(env.action_space), env, scenarios).cost.shape == (1,)
    smaller = gym.make(
        "QuadTrack-v0", disturbance="none", disturbance_bound=bound * 0.999, trajectory="hover"
    )
    with pytest.raises(ValueError, match="below the scenarios' bound"):
        rollout(ZeroPolicy(smaller.action_space), smaller, scenarios)


def test_a_video_frame_gets_its_label_in_the_top_left_corner_and_nowhere_else():
    from sb3_robust.evaluation.video import _labelled

    frame = np.full((120, 160, 3), 255, dtype=np.uint8)
    labelled = _labelled(frame, "RDDPG")
    assert labelled.shape == frame.shape and labelled.dtype == np.uint8
    rows, cols = np.nonzero((labelled != frame).any(axis=-1))
    assert rows.min() >= 5 and rows.max() < 30 and cols.min() >= 8 and cols.max() < 80  # the corner only
    assert labelled.min() == 0  # black ink: the label is drawn, not only anti-aliased
    assert np.array_equal(_labelled(frame, ""), frame)  # an empty label changes nothing
