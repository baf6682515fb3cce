"""The benchmark's configuration: the protocol's options and one small config per study.

:meth:`BenchmarkConfig.from_options` builds it from flat keywords, the names that
:func:`sb3_robust.benchmark.run_benchmark` takes and that the command line's flags fill: a keyword
``<study>_<field>`` (``sweep_bounds``, ``l2_frequencies``, ...) sets that study's field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "STUDIES",
    "AttackConfig",
    "BenchmarkConfig",
    "L2Config",
    "MismatchConfig",
    "SweepConfig",
    "crazyflie_mismatch",
]

STUDIES = ("sweep", "nominal", "attack", "l2", "mismatch")


def crazyflie_mismatch(mass: float, kf: float) -> dict[str, Any]:
    """``QuadTrack-v0``'s mismatch: the simulated drone's mass and K_F scaled (the policy is unchanged)."""
    from gym_quad_adv.crazyflie import CF2X

    return {"params": CF2X.scaled(mass=mass, k_f=kf)}


@dataclass(frozen=True)
class SweepConfig:
    """``sweep``: the protocol at each disturbance bound."""

    bounds: tuple[float, ...] = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    episodes: int | None = None  # None: the protocol's


@dataclass(frozen=True)
class AttackConfig:
    """``attack``: a fresh TD3 attacker per model, against uniform forces of the same bound."""

    steps: int = 20_000  # the attacker's training budget, here and in the l2 study
    episodes: int | None = None
    # The attacker's reward is c_user - eta^2 ||w||^2, here and in the l2 study. 0 (the default): the worst
    # force within the bound, the test; the paper's eta: the game's adversary, which the penalty makes
    # weaker (docs/studies/robustness.md)
    eta: float = 0.0


@dataclass(frozen=True)
class MismatchConfig:
    """``mismatch``: the simulated drone's parameters scaled on a grid, at zero disturbance."""

    scales: tuple[float, ...] = (0.7, 0.85, 1.0, 1.15, 1.3)
    episodes: int | None = None
    kwargs: Callable[[float, float], dict[str, Any]] = crazyflie_mismatch  # (mass, K_F scale) -> env kwargs


@dataclass(frozen=True)
class L2Config:
    """``l2``: the empirical L2 gain from an equilibrium, by sinusoid sweep and by a fresh attacker."""

    frequencies: tuple[float, ...] = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 24.0)
    amplitude: float | None = None  # None: the protocol's bound
    env_kwargs: dict[str, Any] | None = None  # None: the env's equilibrium (hover on QuadTrack-v0)
    reset_options: dict[str, Any] | None = None
    dt: float | None = None  # None: the env's control period
    eta: float | None = None  # drawn on the figure, and each gain checked against it
    sweep_kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BenchmarkConfig:
    """Everything one benchmark run needs besides the policies; checked when built."""

    out: Path = Path("runs/benchmark")
    env_id: str = "QuadTrack-v0"
    trajectories: tuple[str | None, ...] = ("traj1", "traj2")
    episodes: int = 500
    disturbance: str = "uniform"
    bound: float = 0.2
    seed: int = 0
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    horizon: int | None = None
    backend: str = "auto"  # auto: batched for QuadTrack-v0, sequential for other envs
    progress: bool = True
    video_seconds: float = 0.0
    studies: tuple[str, ...] = ()
    sweep: SweepConfig = field(default_factory=SweepConfig)
    attack: AttackConfig = field(default_factory=AttackConfig)
    mismatch: MismatchConfig = field(default_factory=MismatchConfig)
    l2: L2Config = field(default_factory=L2Config)

    def __post_init__(self) -> None:
        studies = tuple(STUDIES) if "all" in self.studies else tuple(self.studies)
        unknown = sorted(set(studies) - set(STUDIES))
        if unknown:
            raise ValueError(f"unknown studies {unknown}; choose from {list(STUDIES)} or 'all'")
        if self.episodes < 1:
            raise ValueError(f"episodes must be >= 1, got {self.episodes}")
        if len(set(self.trajectories)) != len(self.trajectories):
            raise ValueError(
                f"trajectories {list(self.trajectories)} repeat a name, whose episodes would count twice: "
                "give each once"
            )
        # frozen: normalise the fields in place once, so that every reader sees one form
        object.__setattr__(self, "studies", studies)
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "trajectories", tuple(self.trajectories))
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs or {}))

    @property
    def rollout_backend(self) -> str:
        if self.backend == "auto":
            return "batched" if self.env_id == "QuadTrack-v0" else "sequential"
        return self.backend

    def episodes_of(self, study: SweepConfig | AttackConfig | MismatchConfig) -> int:
        """A study's episodes per condition: its own, or the protocol's."""
        return study.episodes or self.episodes

    @classmethod
    def from_options(cls, **options: Any) -> BenchmarkConfig:
        """Build from flat keywords: the protocol's fields by name, a study's as ``<study>_<field>``.

        ``studies_to_run`` is ``studies``, ``eta`` is ``l2_eta``, and ``study_episodes`` sets the
        episodes of every study that is not given its own. Sequences become tuples.
        """
        options = {_ALIASES.get(key, key): value for key, value in options.items()}
        study_episodes = options.pop("study_episodes", None)
        kwargs: dict[str, Any] = {}
        for top in dataclasses.fields(cls):
            nested = top.default_factory
            if isinstance(nested, type) and dataclasses.is_dataclass(nested):  # a study's config
                prefix = f"{top.name}_"
                names = {f.name for f in dataclasses.fields(nested)}
                mine = {
                    key[len(prefix) :]: options.pop(key)
                    for key in list(options)
                    if key.startswith(prefix) and key[len(prefix) :] in names
                }
                if "episodes" in names and mine.get("episodes") is None:
                    mine["episodes"] = study_episodes
                kwargs[top.name] = nested(**{k: _tuple(v) for k, v in mine.items()})
            elif top.name in options:
                kwargs[top.name] = _tuple(options.pop(top.name))
        if options:
            raise TypeError(f"unknown benchmark options {sorted(options)}")
        return cls(**kwargs)


_ALIASES = {"studies_to_run": "studies", "eta": "l2_eta"}


def _tuple(value: Any) -> Any:
    """Lists and tuples as tuples (a frozen config compares equal however its sequences were given)."""
    return tuple(value) if isinstance(value, list | tuple) else value
