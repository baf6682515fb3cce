"""Speed of ``QuadTrack-v0`` against the bare-physics ceiling: ``python -m gym_quad_adv.speed``.

Prints, in one run (``make bench``):

* **env**: ``gymnasium.make("QuadTrack-v0")`` (every wrapper: disturbance channel, frame stack, order
  enforcing) stepped with uniformly random actions, resets included (random actions crash the drone
  within a second or so, so resets are frequent);
* **QuadTrackEnv alone**: the same, on the unwrapped environment (13-vector observation, no channel);
* **ceiling**: the same body in a bare pybullet DIRECT world, with a force and a torque applied and the
  state read back (``getBasePositionAndOrientation`` and ``getBaseVelocity``) at every physics step, in a
  plain Python loop: physics steps/s divided by the 5 substeps of one control step;
* their **ratio** (the goal is at least 0.35);
* with ``--vec-envs N`` (0 skips it), :class:`~gym_quad_adv.vector_env.QuadTrackVecEnv` with ``N`` drones:
  env steps/s (``N`` per batch step) with random actions (resets included) and with hover actions (zero,
  episodes run their full length), best of the rounds.

The two are measured in alternating rounds and each is reported as its best round, so a busy machine
affects both alike. The random actions are drawn before timing. ``--cpu-time`` times with the process's
CPU time instead of the wall clock, which other jobs on a shared machine disturb less.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pybullet

__all__ = ["ceiling_steps_per_second", "env_steps_per_second", "main", "vec_env_steps_per_second"]

_clock = time.perf_counter  # main(--cpu-time) switches to time.process_time


def _bare_world() -> tuple[int, int]:
    from gym_quad_adv.crazyflie import CF2X
    from gym_quad_adv.physics.pybullet_backend import CF2X_URDF

    client = pybullet.connect(pybullet.DIRECT)
    pybullet.setGravity(0.0, 0.0, -CF2X.gravity, physicsClientId=client)
    pybullet.setTimeStep(1.0 / 240.0, physicsClientId=client)
    body = pybullet.loadURDF(
        CF2X_URDF, (0.0, 0.0, 1.0), flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
    )
    # the backend's settings: no damping, no sleeping (a sleeping body would step faster), no velocity clamp
    pybullet.changeDynamics(
        body,
        -1,
        linearDamping=0.0,
        angularDamping=0.0,
        maxJointVelocity=1e6,
        activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
        physicsClientId=client,
    )
    return client, body


def ceiling_steps_per_second(
    control_steps: int = 2000, substeps: int = 5, world: tuple[int, int] | None = None
) -> float:
    """Bare pybullet: physics steps/s with forces applied and state read back, divided by ``substeps``."""
    client, body = world or _bare_world()
    force, torque, origin, frame = (0.0, 0.0, 0.2649), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), pybullet.LINK_FRAME
    pybullet.resetBasePositionAndOrientation(
        body, (0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), physicsClientId=client
    )
    pybullet.resetBaseVelocity(body, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), physicsClientId=client)
    n = control_steps * substeps
    start = _clock()
    for _ in range(n):
        pybullet.applyExternalForce(body, -1, force, origin, frame, client)
        pybullet.applyExternalTorque(body, -1, torque, frame, client)
        pybullet.stepSimulation(client)
        pybullet.getBasePositionAndOrientation(body, client)
        pybullet.getBaseVelocity(body, client)
    elapsed = _clock() - start
    if world is None:
        pybullet.disconnect(client)
    return n / elapsed / substeps


def env_steps_per_second(env, actions: np.ndarray) -> tuple[float, int]:
    """Steps/s of ``env`` over the pre-drawn ``actions`` (resets included); returns ``(rate, resets)``."""
    resets = 0
    start = _clock()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            resets += 1
    return len(actions) / (_clock() - start), resets


def vec_env_steps_per_second(venv, actions: np.ndarray) -> float:
    """Env steps/s of a ``VecEnv`` over the pre-drawn batches ``actions`` (``(steps, N, 4)``)."""
    start = _clock()
    for batch in actions:
        venv.step(batch)
    return actions.shape[0] * actions.shape[1] / (_clock() - start)


def main(argv: list[str] | None = None) -> dict[str, float]:
    import gymnasium as gym

    import gym_quad_adv  # noqa: F401 - registers QuadTrack-v0
    from gym_quad_adv.quad_track import QuadTrackEnv

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="control steps per round")
    parser.add_argument("--rounds", type=int, default=5, help="alternating rounds (best one reported)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cpu-time", action="store_true", help="time with process CPU time, not wall clock")
    parser.add_argument("--vec-envs", type=int, default=1024, help="QuadTrackVecEnv batch size (0: skip it)")
    parser.add_argument("--vec-steps", type=int, default=50, help="QuadTrackVecEnv batch steps per round")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1:
        parser.error(
            f"--steps and --rounds must be positive, got --steps {args.steps} --rounds {args.rounds}"
        )
    global _clock
    _clock = time.process_time if args.cpu_time else time.perf_counter

    env = gym.make("QuadTrack-v0")
    env.reset(seed=args.seed)
    bare = QuadTrackEnv()
    bare.reset(seed=args.seed)
    world = _bare_world()
    rng = np.random.default_rng(args.seed)
    env_rates, bare_rates, ceiling_rates, resets = [], [], [], 0
    for _ in range(args.rounds):
        batch = rng.uniform(-1.0, 1.0, size=(args.steps, 4)).astype(np.float32)
        rate, n_resets = env_steps_per_second(env, batch)
        env_rates.append(rate)
        resets += n_resets
        bare_rates.append(env_steps_per_second(bare, batch)[0])
        ceiling_rates.append(ceiling_steps_per_second(args.steps, world=world))
    env.close()
    bare.close()
    pybullet.disconnect(world[0])

    result = {
        "env_steps_per_s": max(env_rates),
        "bare_env_steps_per_s": max(bare_rates),
        "ceiling_steps_per_s": max(ceiling_rates),
        "episodes_per_round": resets / args.rounds,
    }
    result["ratio"] = result["env_steps_per_s"] / result["ceiling_steps_per_s"]
    result["bare_ratio"] = result["bare_env_steps_per_s"] / result["ceiling_steps_per_s"]
    clock = "CPU time" if args.cpu_time else "wall clock"
    print(f"QuadTrack-v0 benchmark ({args.rounds} alternating rounds of {args.steps} steps, best, {clock})")
    env_rate, ceiling_rate = result["env_steps_per_s"], result["ceiling_steps_per_s"]
    print(f"  env     (gymnasium.make, random actions, resets included): {env_rate:9.0f} steps/s")
    print(f"  ceiling (bare pybullet, forces + state read, / 5 substeps): {ceiling_rate:9.0f} steps/s")
    bare_rate = result["bare_env_steps_per_s"]
    print(f"  QuadTrackEnv alone (unwrapped, same actions):              {bare_rate:9.0f} steps/s")
    print(f"  ratio env / ceiling: {result['ratio']:.2f}   (goal >= 0.35)")
    print(f"  ratio QuadTrackEnv alone / ceiling: {result['bare_ratio']:.2f}")
    print(f"  resets per round: {result['episodes_per_round']:.0f}")
    if args.vec_envs > 0:
        from gym_quad_adv.vector_env import QuadTrackVecEnv

        venv = QuadTrackVecEnv(args.vec_envs, seed=args.seed)
        venv.reset()
        random_rates, hover_rates = [], []
        for _ in range(args.rounds):
            batch = rng.uniform(-1.0, 1.0, size=(args.vec_steps, args.vec_envs, 4)).astype(np.float32)
            random_rates.append(vec_env_steps_per_second(venv, batch))
            hover_rates.append(vec_env_steps_per_second(venv, np.zeros_like(batch)))
        venv.close()
        result["vec_random_steps_per_s"], result["vec_hover_steps_per_s"] = (
            max(random_rates),
            max(hover_rates),
        )
        print(
            f"  QuadTrackVecEnv, N = {args.vec_envs} ({args.vec_steps} batch steps per round, env steps/s):"
        )
        print(f"    random actions (resets included): {result['vec_random_steps_per_s']:9.0f}")
        print(f"    hover actions (no resets):        {result['vec_hover_steps_per_s']:9.0f}")
    return result


if __name__ == "__main__":
    main()
