"""RDDPG on LinearGame-v0: the learned gains against the game Riccati gains, over training, for several eta.

Run: ``python benchmarks/linear_game_convergence.py`` (about 5 minutes on one core). It writes
``docs/_static/rddpg_linear_game_convergence.png`` and prints, per eta, the final gains, the cost ratios
``J(pi, mu*)/J*`` and ``J(pi*, mu)/J*`` (by :func:`gym_quad_adv.linear_game.linear_policy_value` with the
fitted gains) and the critic's relative error against the analytic ``Q*(x, u, w)``.

The setting is the CI test's (``tests/test_rddpg_linear_game.py``): the default plant ``A = 1.05``,
``B = D = Q = R = 1``, ``gamma = 0.9``, 10-step episodes from ``x0 ~ U(-1, 1)``, ``u_max = 5``,
``|w| <= 2``; linear actors (``net_arch pi=[]``: ``tanh(k x + b)`` rescaled), a SiLU critic
``[64, 64]``, both actors started at zero gain.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import gymnasium as gym
import numpy as np
import torch as th

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from gym_quad_adv.linear_game import LinearGameEnv, SaddlePoint, linear_policy_value
from sb3_robust import RDDPG

GAMMA = 0.9
DISTURBANCE_BOUND = 2.0
EPISODE_STEPS = 10

# Why these: a 10-step horizon (gamma = 0.9) and short episodes keep the states in the range where the
# tanh actors are nearly linear, so Q is nearly the analytic quadratic; no random warm-up (it drives the
# unstable plant to large |x|, where the saturated actors make Q non-quadratic); a smooth (SiLU) critic,
# whose curvature in w -- the quantity that sets the adversary's equilibrium -- a ReLU critic gets wrong;
# adversary exploration 0.25 (0.5 N) so that the critic sees that curvature around mu(x).
RDDPG_KWARGS = dict(
    gamma=GAMMA,
    learning_rate=5e-4,
    adversary_learning_rate=5e-4,
    critic_learning_rate=2e-3,
    tau=0.05,
    batch_size=128,
    learning_starts=0,
    action_noise=0.15,
    adversary_noise=0.25,
    target_policy_noise=0.05,
    adversary_target_noise=0.05,
    policy_kwargs=dict(net_arch=dict(pi=[], qf=[64, 64]), activation_fn=th.nn.SiLU),
)


def make_model(eta: float, seed: int = 0, **overrides: object) -> RDDPG:
    """RDDPG on LinearGame-v0 in the benchmark's setting, both actors started at u = 0 and w = 0."""
    env = gym.make("LinearGame-v0", max_episode_steps=EPISODE_STEPS, disturbance_bound=DISTURBANCE_BOUND)
    model = RDDPG("MlpPolicy", env, eta=eta, seed=seed, **{**RDDPG_KWARGS, **overrides})
    with th.no_grad():
        for net in (model.actor, model.actor_target, model.adversary, model.adversary_target):
            net.mu[0].weight.zero_()
            net.mu[0].bias.zero_()
    return model


def fitted_gains(model: RDDPG, span: float = 0.5) -> tuple[float, float]:
    """Least-squares slopes of ``u = pi(x)`` and ``w = mu(x)`` (physical units) over ``[-span, span]``."""
    x = np.linspace(-span, span, 41)
    obs = x.reshape(-1, 1).astype(np.float32)
    u, _ = model.predict(obs, deterministic=True)
    w = model.predict_disturbance(obs)
    design = np.c_[x, np.ones_like(x)]
    k_user = np.linalg.lstsq(design, u[:, 0], rcond=None)[0][0]
    k_adversary = np.linalg.lstsq(design, w[:, 0], rcond=None)[0][0]
    return float(k_user), float(k_adversary)


def cost_ratios(
    game: LinearGameEnv, saddle: SaddlePoint, k_user: float, k_adversary: float
) -> tuple[float, float]:
    """``J(pi, mu*)/J*`` and ``J(pi*, mu)/J*`` for the fitted linear gains (inf when unstable)."""
    ratios = []
    for ku, kw in ((np.array([[k_user]]), saddle.K_adversary), (saddle.K_user, np.array([[k_adversary]]))):
        try:
            ratios.append(
                float(linear_policy_value(game, ku, kw, saddle.eta, saddle.gamma)[0, 0] / saddle.P[0, 0])
            )
        except ValueError:
            ratios.append(float("inf"))
    return ratios[0], ratios[1]


def critic_error(model: RDDPG, game: LinearGameEnv, saddle: SaddlePoint, n: int = 500) -> float:
    """Relative RMS error of ``Q_1(x, u, w) - Q_1(0, 0, 0)`` against the analytic ``Q*(x, u, w)``.

    Points near the saddle trajectories: ``x ~ U(-1, 1)``, ``u = K_u x + U(-0.5, 0.5)``,
    ``w = K_w x + U(-0.5, 0.5)``. The constant ``Q_1(0, 0, 0)`` is the bias that target smoothing adds
    (a constant: it moves no gradient).
    """
    rng = np.random.default_rng(123)
    x = rng.uniform(-1, 1, (n, 1))
    u = x * saddle.K_user[0, 0] + rng.uniform(-0.5, 0.5, (n, 1))
    w = x * saddle.K_adversary[0, 0] + rng.uniform(-0.5, 0.5, (n, 1))
    u_scaled = u / game.action_space.high[0]
    w_scaled = w / DISTURBANCE_BOUND
    with th.no_grad():
        obs = th.tensor(np.r_[x, [[0.0]]], dtype=th.float32)
        actions = th.tensor(np.r_[np.c_[u_scaled, w_scaled], [[0.0, 0.0]]], dtype=th.float32)
        q = model.critic.q1_forward(obs, actions).numpy().ravel()
    learned = q[:-1] - q[-1]
    analytic = saddle.q_value(x, u, w, game)
    return float(np.sqrt(np.mean((learned - analytic) ** 2) / np.mean(analytic**2)))


def run(eta: float, steps: int, checkpoints: int, seed: int) -> dict[str, list[float]]:
    game = LinearGameEnv()
    saddle = game.saddle_point(eta, GAMMA)
    model = make_model(eta, seed)
    history: dict[str, list[float]] = {"steps": [0], "k_user": [0.0], "k_adversary": [0.0]}
    start = time.time()
    for _ in range(checkpoints):
        model.learn(steps // checkpoints, reset_num_timesteps=False)
        k_user, k_adversary = fitted_gains(model)
        history["steps"].append(model.num_timesteps)
        history["k_user"].append(k_user)
        history["k_adversary"].append(k_adversary)
    r_user, r_adversary = cost_ratios(game, saddle, history["k_user"][-1], history["k_adversary"][-1])
    history.update(
        eta=eta,
        seed=seed,
        wall_s=time.time() - start,
        K_user=float(saddle.K_user[0, 0]),
        K_adversary=float(saddle.K_adversary[0, 0]),
        ratio_user=r_user,
        ratio_adversary=r_adversary,
        critic_error=critic_error(model, game, saddle),
    )
    return history


def plot(results: list[dict], path: pathlib.Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for result, color in zip(results, colors, strict=False):
        for ax, key, exact in ((axes[0], "k_user", "K_user"), (axes[1], "k_adversary", "K_adversary")):
            ax.plot(result["steps"], result[key], color=color, label=f"eta = {result['eta']:g}")
            ax.axhline(result[exact], color=color, linestyle="--", linewidth=1)
    axes[0].set_title("user gain $K_u$ (dashed: Riccati)")
    axes[1].set_title("adversary gain $K_w$ (dashed: Riccati)")
    for ax in axes:
        ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
    axes[0].legend()
    fig.suptitle(f"RDDPG on LinearGame-v0 (A = 1.05, gamma = {GAMMA})")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--etas", type=float, nargs="+", default=[1.45, 1.6, 2.0])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--checkpoints", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--out", type=pathlib.Path, default=pathlib.Path("docs/_static/rddpg_linear_game_convergence.png")
    )
    args = parser.parse_args()
    th.set_num_threads(1)
    results = []
    for eta in args.etas:
        result = run(eta, args.steps, args.checkpoints, args.seed)
        results.append(result)
        print(
            f"eta={eta:g}: K_user {result['k_user'][-1]:+.3f} (Riccati {result['K_user']:+.3f}), "
            f"K_adversary {result['k_adversary'][-1]:+.3f} (Riccati {result['K_adversary']:+.3f}), "
            f"J(pi,mu*)/J* = {result['ratio_user']:.4f}, J(pi*,mu)/J* = {result['ratio_adversary']:.4f}, "
            f"critic rel. error {result['critic_error']:.3f}, {result['wall_s']:.0f} s",
            flush=True,
        )
    plot(results, args.out)
    args.out.with_suffix(".json").write_text(json.dumps(results, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
