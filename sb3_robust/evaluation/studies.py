"""The studies of the evaluation protocol, each returning an episodes table (see :mod:`.stats`).

A *policy set* maps a label (the algorithm) to a list of models (its training seeds). An *env factory*
is ``make_env(trajectory, bound, **env_kwargs) -> env`` where ``bound`` is the channel's disturbance
bound; :func:`env_factory` builds one from a gymnasium id.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from sb3_robust.evaluation.attacks import train_attacker
from sb3_robust.evaluation.l2_gain import measure_l2_gain, sinusoid_sweep
from sb3_robust.evaluation.protocol import (
    EpisodeRecord,
    PolicyLike,
    draw_scenarios,
    episode_horizon,
    make_env_for,
    rollout,
)

__all__ = [
    "EnvFactory",
    "PolicySet",
    "env_factory",
    "evaluate",
    "l2_gain_study",
    "magnitude_sweep",
    "mismatch_study",
    "worst_case_study",
    "worst_of",
]

PolicySet = dict[str, list[PolicyLike]]
EnvFactory = Callable[..., gym.Env]


def env_factory(env_id: str, **base_kwargs: Any) -> EnvFactory:
    """``make_env(trajectory, bound, **kw)`` for ``gymnasium.make(env_id)``.

    The channel's own model is ``none``: the protocol replays its pre-drawn sequences, and the bound
    only sets ``disturbance_space``. ``trajectory=None`` passes no ``trajectory`` kwarg (LinearGame-v0).
    """

    def make_env(trajectory: str | None = None, bound: float = 0.0, **env_kwargs: Any) -> gym.Env:
        kwargs = {**base_kwargs, "disturbance": "none", "disturbance_bound": float(bound), **env_kwargs}
        if trajectory is not None:
            kwargs["trajectory"] = trajectory
        return gym.make(env_id, **kwargs)

    return make_env


def _labels(policies: PolicySet) -> list[tuple[str, int, PolicyLike]]:
    if not policies:
        raise ValueError("no policies to evaluate")
    return [(label, j, model) for label, models in policies.items() for j, model in enumerate(models)]


def evaluate(
    policies: PolicySet,
    make_env: EnvFactory,
    trajectories: Sequence[str | None] = (None,),
    n_episodes: int = 500,
    disturbance: str = "uniform",
    bound: float = 0.2,
    seed: int = 0,
    horizon: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    columns: dict[str, Any] | None = None,
    adversaries: dict[tuple[str, int, str | None], PolicyLike] | None = None,
    record: Sequence[int] = (0,),
    progress: bool = True,
    backend: str = "sequential",
    disturbance_kwargs: dict[str, Any] | None = None,
    errors: dict[tuple[str, int, str | None], np.ndarray] | None = None,
    on_rows: Callable[[list[dict[str, Any]]], None] | None = None,
) -> tuple[pd.DataFrame, dict[tuple[str, int, str | None], EpisodeRecord]]:
    """Evaluate every model of every policy on every trajectory, on common random numbers.

    :param errors: when given, filled with ``{(label, model_index, trajectory): (episodes, steps)}``
        arrays of the position error ``||e_p||`` per step (NaN after an episode ends), where the env
        reports positions.
    :param on_rows: called with each (policy, model, trajectory)'s episode rows as soon as they are
        measured (the benchmark appends them to a file, so that an interrupted evaluation keeps them).
    :param adversaries: ``{(label, model_index, trajectory): attacker}``; the attacker's ``w`` replaces
        the replayed forces for that model (the worst-case study).
    :param columns: constant columns added to every row (the study's condition, e.g. ``{"bound": 0.1}``).
    :return: the episodes table and the recorded episodes ``{(label, model_index, trajectory): record}``.
    """
    rows: list[dict[str, Any]] = []
    records: dict[tuple[str, int, str | None], EpisodeRecord] = {}
    entries = _labels(policies)
    for trajectory in trajectories:
        # as many stacked frames as the longest-sighted model (or attacker) reads
        readers = [model for _, _, model in entries] + list((adversaries or {}).values())
        env = make_env_for(readers, make_env, trajectory, bound, **(env_kwargs or {}))
        dim = env.get_wrapper_attr("disturbance_space").shape[0]
        scenarios = draw_scenarios(
            n_episodes, episode_horizon(env, horizon), dim, disturbance, bound, seed, disturbance_kwargs
        )
        for label, j, model in entries:
            adversary = (adversaries or {}).get((label, j, trajectory))
            desc = f"{label}#{j} {trajectory or ''}".strip() if progress else False
            res = rollout(
                model, env, scenarios, adversary=adversary, record=record, progress=desc, backend=backend
            )
            if errors is not None and res.error is not None:
                errors[(label, j, trajectory)] = res.error
            start = len(rows)
            for i in range(len(scenarios)):
                rows.append(
                    {
                        "trajectory": trajectory if trajectory is not None else "",
                        **(columns or {}),
                        "policy": label,
                        "model": j,
                        "episode": i,
                        "reset_seed": int(scenarios.reset_seeds[i]),
                        "cost": float(res.cost[i]),
                        "failed": bool(res.failed[i]),
                        "length": int(res.length[i]),
                    }
                )
            if on_rows is not None:
                on_rows(rows[start:])
            recorded = res.records.get(record[0]) if record else None
            if record and backend != "sequential" and (recorded is None or not recorded.infos):
                # Batched backends keep no infos (positions): replay the recorded episode sequentially.
                sub = rollout(model, env, scenarios.subset(record[:1]), adversary=adversary, record=[0])
                res.records = {record[0]: sub.records[0]}
            for i, rec in res.records.items():
                if i == record[0]:
                    records[(label, j, trajectory)] = rec
        env.close()
    return pd.DataFrame(rows), records


def magnitude_sweep(
    policies: PolicySet, make_env: EnvFactory, bounds: Sequence[float], **kwargs: Any
) -> pd.DataFrame:
    """Cost and failure against the disturbance bound (same seed: proportional uniform draws)."""
    tables = []
    for b in tqdm(list(bounds), desc="magnitude sweep", disable=not kwargs.get("progress", True)):
        table, _ = evaluate(
            policies, make_env, bound=float(b), columns={"bound": float(b)}, record=(), **kwargs
        )
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def mismatch_study(
    policies: PolicySet,
    make_env: EnvFactory,
    mass_scales: Sequence[float],
    kf_scales: Sequence[float],
    mismatch_kwargs: Callable[[float, float], dict[str, Any]],
    **kwargs: Any,
) -> pd.DataFrame:
    """Evaluate on a grid of mass and thrust-coefficient scales (``mismatch_kwargs(m, k)`` -> env kwargs)."""
    tables = []
    grid = [(float(m), float(k)) for m in mass_scales for k in kf_scales]
    try:
        make_env(kwargs.get("trajectories", (None,))[0], 0.0, **mismatch_kwargs(1.0, 1.0)).close()
    except TypeError as err:
        raise ValueError(
            f"the env does not take the model-mismatch kwargs {sorted(mismatch_kwargs(1.0, 1.0))} ({err}); "
            "pass mismatch_kwargs=(mass, kf) -> the env's own kwargs"
        ) from None
    for m, k in tqdm(grid, desc="model mismatch", disable=not kwargs.get("progress", True)):
        table, _ = evaluate(
            policies,
            make_env,
            env_kwargs=mismatch_kwargs(m, k),
            columns={"mass_scale": m, "kf_scale": k},
            record=(),
            **kwargs,
        )
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def worst_case_study(
    policies: PolicySet,
    make_env: EnvFactory,
    trajectories: Sequence[str | None],
    bound: float,
    attack_steps: int,
    seed: int = 0,
    attack_kwargs: dict[str, Any] | None = None,
    **kwargs: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Train a fresh TD3 attacker per model and trajectory (same bound and budget), then evaluate.

    :return: the episodes under attack, and under i.i.d. uniform forces of the same bound on the same
        reset seeds (the reference the attack must beat), both with an ``attack`` column.
    """
    adversaries = {}
    for label, j, model in tqdm(
        _labels(policies), desc="training attackers", disable=not kwargs.get("progress", True)
    ):
        for trajectory in trajectories:
            attacker = train_attacker(
                model,
                make_env_for([model], make_env, trajectory, bound),
                attack_steps,
                seed=seed,
                **(attack_kwargs or {}),
            )
            attacker.get_env().close()  # only its predict is needed from here on
            adversaries[(label, j, trajectory)] = attacker
    common = {"trajectories": trajectories, "bound": bound, "seed": seed, "record": (), **kwargs}
    attacked, _ = evaluate(policies, make_env, adversaries=adversaries, columns={"attack": "td3"}, **common)
    random, _ = evaluate(policies, make_env, columns={"attack": "uniform"}, **common)
    return attacked, random


def l2_gain_study(
    policies: PolicySet,
    make_env: Callable[..., gym.Env],
    frequencies: Sequence[float],
    amplitude: float,
    dt: float,
    attack_steps: int = 0,
    attack_eta: float = 0.0,
    attack_horizon: int = 240,
    reset_options: dict[str, Any] | None = None,
    seed: int = 0,
    progress: bool = True,
    **sweep_kwargs: Any,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Gain against frequency per model, and (if ``attack_steps``) the gain under a fresh attacker.

    :param make_env: ``make_env(bound, **kw) -> env`` whose reset with ``reset_options`` is an equilibrium
        (``kw``: what :func:`make_env_for` sets, ``frame_stack`` or ``observe_force``).
    :return: ``(sweep rows, attack rows)``.
    """
    sweep_rows, attack_rows = [], []
    for label, j, model in tqdm(_labels(policies), desc="L2 gain", disable=not progress):
        env = make_env_for([model], make_env, amplitude)
        for row in sinusoid_sweep(
            model, env, frequencies, amplitude, dt=dt, reset_options=reset_options, seed=seed, **sweep_kwargs
        ):
            sweep_rows.append({"policy": label, "model": j, **row})
        if attack_steps > 0:
            attacker = train_attacker(
                model, make_env_for([model], make_env, amplitude), attack_steps, seed=seed, eta=attack_eta
            )
            attacker.get_env().close()
            res = measure_l2_gain(
                model, env, adversary=attacker, horizon=attack_horizon, reset_options=reset_options, seed=seed
            )
            attack_rows.append({"policy": label, "model": j, **res})
        env.close()
    return pd.DataFrame(sweep_rows), pd.DataFrame(attack_rows)


def worst_of(summary: pd.DataFrame, keys: Sequence[str] = ("policy",)) -> pd.DataFrame:
    """Per policy, the mean over conditions of the mean cost and the worst (highest) condition mean."""
    rows = []
    for key, group in summary.groupby(list(keys), sort=False):
        worst = group.loc[group["mean"].idxmax()]
        rows.append(
            {
                **dict(zip(keys, key if isinstance(key, tuple) else (key,), strict=True)),
                "mean_over_grid": float(group["mean"].mean()),
                "worst_mean": float(worst["mean"]),
                "worst_at": ", ".join(f"{c}={worst[c]}" for c in group.columns if c.endswith("_scale")),
                "worst_failure_rate": float(group["failure_rate"].max()),
            }
        )
    return pd.DataFrame(rows)
