"""The ``batched`` rollout backend: every episode steps together, one policy forward per step.

``rollout(..., backend="batched")`` takes the same arguments and returns the same
:class:`~sb3_robust.evaluation.protocol.Rollouts` as the sequential backend. For ``QuadTrack-v0`` it
rebuilds the env's configuration (``env.spec.kwargs``) as a
:class:`~gym_quad_adv.vector_env.QuadTrackVecEnv` on the vectorized numpy backend, seeds slot ``i`` with
the scenario's reset seed and replays its disturbance sequence, and steps up to ``batch_size`` episodes
at once. Episodes that end keep their totals and their slots stay at the terminal state.

The numpy backend is the pybullet backend's model (``tests/test_backends.py`` checks them against each
other), and ``tests/test_batched_evaluation.py`` checks that the batched costs equal the sequential ones
on the same backend with the same scenarios.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust.evaluation.protocol import (
    EpisodeRecord,
    PolicyLike,
    Rollouts,
    Scenarios,
    policy_action,
    register_backend,
)

__all__ = ["BATCH_SIZE", "batched_rollout", "vec_env_for"]

#: episodes stepped together (the scaling benchmark shows throughput flattening beyond about 1024)
BATCH_SIZE = 1024
_CHANNEL_KWARGS = ("disturbance", "disturbance_bound", "disturbance_kwargs")


def vec_env_for(env: gym.Env, num_envs: int) -> QuadTrackVecEnv:
    """A :class:`QuadTrackVecEnv` with the configuration of ``env`` (made by ``gymnasium.make``)."""
    spec = getattr(env, "spec", None)
    if spec is None or spec.id != "QuadTrack-v0":
        raise ValueError(
            "the batched backend runs QuadTrack-v0 made by gymnasium.make (it rebuilds the env from its "
            f"spec); got {getattr(spec, 'id', type(env).__name__)!r}: use backend='sequential'"
        )
    kwargs = dict(spec.kwargs)
    kwargs.pop("backend", None)
    # the episode ends at gymnasium's TimeLimit, or earlier at the older episode_steps argument's
    limits = [steps for steps in (spec.max_episode_steps, kwargs.pop("episode_steps", None)) if steps]
    if limits:
        kwargs["episode_steps"] = min(limits)
    channel = {key: kwargs.pop(key) for key in _CHANNEL_KWARGS if key in kwargs}
    return QuadTrackVecEnv(
        num_envs,
        auto_reset=False,  # each slot flies its scenario once
        disturbance="none",  # the scenarios' sequences are replayed
        disturbance_bound=channel.get("disturbance_bound", 0.1),
        **kwargs,
    )


def _record(traces: dict[str, list], slot: int, length: int) -> EpisodeRecord:
    return EpisodeRecord(
        np.asarray([o[slot] for o in traces["obs"][: length + 1]]),
        np.asarray([a[slot] for a in traces["act"][:length]]),
        np.asarray([w[slot] for w in traces["w"][:length]]),
        np.asarray([c[slot] for c in traces["c"][:length]]),
    )


def batched_rollout(
    policy: PolicyLike,
    env: gym.Env,
    scenarios: Scenarios,
    adversary: PolicyLike | None,
    record: Sequence[int],
    reset_options: dict[str, Any] | None,
    progress: bool | str,
    batch_size: int = BATCH_SIZE,
) -> Rollouts:
    """The batched counterpart of the sequential backend (see the module docstring)."""
    n, horizon = len(scenarios), scenarios.horizon
    result = Rollouts.empty(n, horizon)
    weights = getattr(env.unwrapped, "cost_weights", None)  # vec_env_for names a non-QuadTrack env below
    alpha = float(weights.alpha) if weights is not None else 0.0  # ||e_p||^2 = cost_position / alpha
    if alpha <= 0:
        result.error = None  # the position term is switched off: no error to report
    cost, failed, length, records = result.cost, result.failed, result.length, result.records
    keep = sorted(set(int(i) for i in record))
    starts = range(0, n, batch_size)
    bar = tqdm(
        total=n, desc=progress if isinstance(progress, str) else "episodes", disable=not progress, leave=False
    )
    for start in starts:
        index = np.arange(start, min(start + batch_size, n))
        venv = vec_env_for(env, len(index))
        venv._seeds = [int(s) for s in scenarios.reset_seeds[index]]
        venv.set_options(
            [{**(reset_options or {}), "disturbance_sequence": scenarios.disturbances[i]} for i in index]
        )
        obs = venv.reset()
        active = np.ones(len(index), dtype=bool)
        total = np.zeros(len(index))
        steps = np.zeros(len(index), dtype=np.int64)
        ended_failed = np.zeros(len(index), dtype=bool)
        traces: dict[str, list] = {"obs": [obs.copy()], "act": [], "w": [], "c": []}
        for t in range(horizon):
            # Ended episodes keep stepping with the batch. Their drones get a zero command (hover thrust)
            # and the policy sees a drone hovering on its target for them: a failed drone left to the
            # policy can spin up until its state overflows, and a NaN there would stop the whole batch.
            # No active slot depends on them.
            some_ended = not active.all()
            if some_ended:
                obs = np.where(active[:, None], obs, venv.neutral_observation).astype(obs.dtype)
            u = policy_action(policy, obs).reshape(len(index), -1)
            action = (
                u
                if adversary is None
                else np.concatenate([u, policy_action(adversary, obs).reshape(len(index), -1)], axis=1)
            )
            if some_ended:
                action = np.where(active[:, None], action, 0.0)
            obs, _, dones, infos = venv.step(action)
            step_cost = venv.last_costs["cost_user"]  # float64, as the single env's reward
            total += np.where(active, step_cost, 0.0)
            result.error[index, t] = np.where(
                active, np.sqrt(venv.last_costs["cost_position"] / alpha), np.nan
            )
            steps += active
            ended_failed |= active & venv.last_costs["failure"]
            if keep:
                traces["act"].append(u.copy()), traces["w"].append(venv.last_disturbance.copy())
                flown = obs.copy()  # an ended slot shows its terminal observation
                for slot in np.flatnonzero(dones):
                    flown[slot] = infos[slot].get("terminal_observation", flown[slot])
                traces["c"].append(step_cost.copy()), traces["obs"].append(flown)
            active &= ~dones
            if not active.any():
                break
        venv.close()
        cost[index], failed[index], length[index] = total, ended_failed, steps
        for i in keep:
            if start <= i < start + len(index):
                records[i] = _record(traces, i - start, int(steps[i - start]))
        bar.update(len(index))
    bar.close()
    return result


register_backend("batched", batched_rollout)
