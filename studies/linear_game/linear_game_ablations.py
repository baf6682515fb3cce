"""What the LinearGame-v0 setting of RDDPG depends on: one change at a time, and an exact-fit check.

    .venv/bin/python studies/linear_game/linear_game_ablations.py      # about 5 minutes on one core

Each run is ``benchmarks/linear_game_convergence.py``'s setting at ``eta = 1.45`` (seed 0, 3000 steps)
with one change: a ReLU critic, little adversary exploration, or the default random actor initialisation
with a random warm-up. The check ``fqi`` fits Q of the *saddle* policies to the replay data by exact
least squares on quadratic features (fitted Q iteration), with and without a random warm-up: it
separates what the data allow from what the network's training does.
"""

from __future__ import annotations

import importlib.util
import pathlib

import numpy as np
import torch as th

from gym_quad_adv.linear_game import LinearGameEnv
from sb3_robust import RDDPG

#: the convergence benchmark, whose setting and model each ablation changes one thing of
CONVERGENCE = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / "linear_game_convergence.py"
SPEC = importlib.util.spec_from_file_location("linear_game_convergence", CONVERGENCE)
bench = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(bench)
ETA = 1.45


def fqi_q_ww(learning_starts: int, steps: int = 3000) -> float:
    """``Q_ww`` (physical units) of the saddle policies, by exact fitted Q iteration on the collected data."""
    game = LinearGameEnv()
    saddle = game.saddle_point(ETA, bench.GAMMA)
    model = bench.make_model(
        ETA, 0, learning_starts=learning_starts, learning_rate=1e-12, adversary_learning_rate=1e-12
    )
    with th.no_grad():  # both players at the saddle gains, frozen
        for net, gain, scale in (
            (model.actor, saddle.K_user[0, 0], game.action_space.high[0]),
            (model.actor_target, saddle.K_user[0, 0], game.action_space.high[0]),
            (model.adversary, saddle.K_adversary[0, 0], bench.DISTURBANCE_BOUND),
            (model.adversary_target, saddle.K_adversary[0, 0], bench.DISTURBANCE_BOUND),
        ):
            net.mu[0].weight.fill_(gain / scale)
    model.learn(steps)
    buffer = model.replay_buffer
    batch = buffer._get_samples(np.arange(buffer.pos))
    u_max, w_max = game.action_space.high[0], bench.DISTURBANCE_BOUND
    x, a = batch.observations.numpy()[:, 0], batch.actions.numpy()
    x_next = batch.next_observations.numpy()[:, 0]
    with th.no_grad():
        u_next = model.actor_target(batch.next_observations).numpy()[:, 0] * u_max
        w_next = model.adversary_target(batch.next_observations).numpy()[:, 0] * w_max

    def features(x: np.ndarray, u: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.c_[x * x, u * u, w * w, x * u, x * w, u * w, x, u, w, np.ones_like(x)]

    now, nxt = features(x, a[:, 0] * u_max, a[:, 1] * w_max), features(x_next, u_next, w_next)
    cost, done = -batch.rewards.numpy()[:, 0], batch.dones.numpy()[:, 0]
    theta = np.zeros(now.shape[1])
    for _ in range(300):
        theta = np.linalg.lstsq(now, cost + bench.GAMMA * (1 - done) * (nxt @ theta), rcond=None)[0]
    return float(theta[2])


def main() -> None:
    th.set_num_threads(1)
    game = LinearGameEnv()
    saddle = game.saddle_point(ETA, bench.GAMMA)
    exact = -(ETA**2) + bench.GAMMA * saddle.P[0, 0]
    print(f"Q_ww of the saddle point: {exact:.3f}")
    for learning_starts in (0, 100):
        print(f"fqi, learning_starts={learning_starts}: Q_ww = {fqi_q_ww(learning_starts):.3f}", flush=True)
    variants = {
        "relu critic": dict(policy_kwargs=dict(net_arch=dict(pi=[], qf=[64, 64]), activation_fn=th.nn.ReLU)),
        "adversary_noise=0.05": dict(adversary_noise=0.05),
    }
    for name, overrides in variants.items():
        model = bench.make_model(ETA, 0, **overrides)
        model.learn(3000)
        k_user, k_adversary = bench.fitted_gains(model)
        print(f"{name}: K_user {k_user:+.3f}, K_adversary {k_adversary:+.3f}", flush=True)
    # The default random initialisation of the actors and a random warm-up, instead of zero gains
    env = bench.gym.make("LinearGame-v0", max_episode_steps=bench.EPISODE_STEPS, disturbance_bound=2.0)
    model = RDDPG("MlpPolicy", env, eta=ETA, seed=0, **{**bench.RDDPG_KWARGS, "learning_starts": 100})
    model.learn(3000)
    k_user, k_adversary = bench.fitted_gains(model)
    print(f"random init + warm-up: K_user {k_user:+.3f}, K_adversary {k_adversary:+.3f}", flush=True)
    print(f"(saddle: K_user {saddle.K_user[0, 0]:+.3f}, K_adversary {saddle.K_adversary[0, 0]:+.3f})")


if __name__ == "__main__":
    main()
