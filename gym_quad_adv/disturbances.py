"""Disturbance models: what the force ``w`` is when no adversary chooses it.

Every model draws ``w`` in the units of the disturbance channel (newtons for ``QuadTrack-v0``), inside
the box ``[-bound, bound]^dim``. A model is reset once per episode with the channel's random generator
and then sampled once per control step. ``batch_shape`` lets the vectorized backend draw ``N`` episodes
at once with one call; the sequential and batched paths use the same formulas.

=============  ==================================================================================
name           ``w_k``
=============  ==================================================================================
``none``       ``0`` (nominal)
``uniform``    i.i.d. ``U(-bound, bound)`` per axis, drawn at every control step (the paper's test)
``constant``   one ``U(-bound, bound)`` draw per axis, held for the whole episode
``gusts``      piecewise constant: a new ``U(-bound, bound)`` value after each switching time;
               switching is a Bernoulli trial per step with mean hold ``mean_hold_steps``
``sinusoid``   ``bound * sin(2 pi f t_k + phase_i)``, ``t_k = k * dt``; the phase is drawn per axis
               at reset unless given
=============  ==================================================================================

:class:`ReplayedSequence` replays a given sequence (the channel's ``disturbance_sequence`` reset option).
It was called ``Sequence``, which shadowed :class:`collections.abc.Sequence`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "DISTURBANCE_MODELS",
    "Constant",
    "DisturbanceModel",
    "Gusts",
    "NoDisturbance",
    "ReplayedSequence",
    "Sinusoid",
    "Uniform",
    "make_disturbance",
]


_ONE_EPISODE = np.ones((), dtype=bool)  # the redraw mask of an unbatched reset (np.ones costs a call)
_ONE_EPISODE.flags.writeable = False


class DisturbanceModel:
    """Base class: ``reset`` once per episode, then ``sample`` once per control step.

    :param dim: number of disturbance components.
    :param bound: half-width of the box ``[-bound, bound]^dim``; must be finite and non-negative.
    """

    name = "base"
    #: whether every draw lies in ``[-bound, bound]`` by construction (the channel then skips its clip)
    draws_inside_bound = False

    def __init__(self, dim: int = 3, bound: float = 0.1) -> None:
        if isinstance(bound, bool) or not isinstance(bound, (int, float, np.integer, np.floating)):
            raise ValueError(f"disturbance_bound must be a number of newtons (such as 0.2), got {bound!r}")
        if not np.isfinite(bound) or bound < 0:
            raise ValueError(f"disturbance bound must be a finite number >= 0, got {bound!r}")
        if int(dim) < 1:
            raise ValueError(f"disturbance dim must be >= 1, got {dim!r}")
        self.dim = int(dim)
        self.bound = float(bound)
        self.batch_shape: tuple[int, ...] = ()
        # per-episode step counters k, so that one episode of a batch can restart (vectorized auto-reset);
        # a plain int for a single episode (incrementing a 0-d array costs more than a whole draw)
        self._k: int | np.ndarray = 0

    @property
    def shape(self) -> tuple[int, ...]:
        return (*self.batch_shape, self.dim)

    def reset(self, rng: np.random.Generator, batch_shape: tuple[int, ...] = ()) -> None:
        """Start a new episode (or ``batch_shape`` episodes at once)."""
        self.batch_shape = tuple(batch_shape)
        self._k = np.zeros(self.batch_shape, dtype=np.int64) if self.batch_shape else 0
        self._redraw(rng, np.ones(self.batch_shape, dtype=bool) if self.batch_shape else _ONE_EPISODE)

    def reset_where(self, rng: np.random.Generator, mask: np.ndarray) -> None:
        """Restart only the batched episodes where ``mask`` (shape ``batch_shape``) is True."""
        if not self.batch_shape:
            raise ValueError("reset_where restarts episodes of a batch; call reset(rng) for a single episode")
        mask = np.asarray(mask, dtype=bool)
        self._k[mask] = 0
        self._redraw(rng, mask)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """Return ``w_k`` with shape ``batch_shape + (dim,)`` and advance ``k``."""
        w = self._draw(rng)
        self._k += 1
        return w

    def sample_list(self, rng: np.random.Generator) -> list[float]:
        """:meth:`sample` for a single episode, as a list of floats (the single environment's step path).

        The same values as ``sample(rng).tolist()`` from the same generator state; models override it
        where numpy's per-call cost on a 3-vector exceeds the arithmetic.
        """
        return self.sample(rng).tolist()

    def _redraw(self, rng: np.random.Generator, mask: np.ndarray) -> None:
        """Draw the per-episode state (held value, phase...) of the episodes in ``mask``."""

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim}, bound={self.bound})"


class NoDisturbance(DisturbanceModel):
    name = "none"
    draws_inside_bound = True

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(self.shape)

    def sample_list(self, rng: np.random.Generator) -> list[float]:
        self._k += 1
        return [0.0] * self.dim


class Uniform(DisturbanceModel):
    name = "uniform"
    draws_inside_bound = True

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-self.bound, self.bound, size=self.shape)

    def sample_list(self, rng: np.random.Generator) -> list[float]:
        # numpy's uniform is low + (high - low) * U on the same doubles, so this is bit-identical
        self._k += 1
        low, span = -self.bound, 2.0 * self.bound
        return [low + span * u for u in rng.random(self.dim).tolist()]


class Constant(DisturbanceModel):
    name = "constant"
    draws_inside_bound = True

    def _redraw(self, rng: np.random.Generator, mask: np.ndarray) -> None:
        fresh = rng.uniform(-self.bound, self.bound, size=self.shape)
        self._value = fresh if mask.all() else np.where(mask[..., None], fresh, self._value)

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        return self._value.copy()


class Gusts(DisturbanceModel):
    """Piecewise-constant gusts with geometric hold times (mean ``mean_hold_steps`` control steps)."""

    name = "gusts"
    draws_inside_bound = True

    def __init__(self, dim: int = 3, bound: float = 0.1, mean_hold_steps: float = 24.0) -> None:
        super().__init__(dim, bound)
        if not mean_hold_steps >= 1:
            raise ValueError(f"gusts: mean_hold_steps must be >= 1, got {mean_hold_steps!r}")
        self.switch_probability = 1.0 / float(mean_hold_steps)

    def _redraw(self, rng: np.random.Generator, mask: np.ndarray) -> None:
        fresh = rng.uniform(-self.bound, self.bound, size=self.shape)
        self._value = fresh if mask.all() else np.where(mask[..., None], fresh, self._value)

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        switch = rng.random(size=(*self.batch_shape, 1)) < self.switch_probability
        fresh = rng.uniform(-self.bound, self.bound, size=self.shape)
        self._value = np.where(switch, fresh, self._value)
        return self._value.copy()


class Sinusoid(DisturbanceModel):
    """``w_i(t) = bound * sin(2 pi frequency t + phase_i)`` sampled at the control period ``dt``."""

    name = "sinusoid"
    draws_inside_bound = True

    def __init__(
        self,
        dim: int = 3,
        bound: float = 0.1,
        frequency: float = 1.0,
        phase: float | np.ndarray | None = None,
        dt: float = 1.0 / 48.0,
    ) -> None:
        super().__init__(dim, bound)
        if not (np.isfinite(frequency) and frequency >= 0):
            raise ValueError(f"sinusoid: frequency must be a finite number >= 0 Hz, got {frequency!r}")
        if not dt > 0:
            raise ValueError(f"sinusoid: dt must be > 0 s, got {dt!r}")
        self.frequency = float(frequency)
        self.fixed_phase = None if phase is None else np.broadcast_to(np.asarray(phase, float), (dim,))
        self.dt = float(dt)

    def _redraw(self, rng: np.random.Generator, mask: np.ndarray) -> None:
        if self.fixed_phase is None:
            fresh = rng.uniform(0.0, 2 * np.pi, size=self.shape)
        else:
            fresh = np.broadcast_to(self.fixed_phase, self.shape).copy()
        self._phase = fresh if mask.all() else np.where(mask[..., None], fresh, self._phase)

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        t = np.asarray(self._k)[..., None] * self.dt
        return self.bound * np.sin(2 * np.pi * self.frequency * t + self._phase)


class ReplayedSequence(DisturbanceModel):
    """Replays a given sequence ``values[k]`` (shape ``(T, dim)`` or ``(T, *batch, dim)``); zero after it."""

    name = "sequence"

    def __init__(self, values: np.ndarray, bound: float | None = None) -> None:
        values = np.asarray(values, dtype=np.float64)
        if values.ndim < 2 or not np.all(np.isfinite(values)):
            raise ValueError("a disturbance sequence must be a finite array of shape (T, ..., dim)")
        super().__init__(values.shape[-1], float(np.max(np.abs(values))) if bound is None else bound)
        self.values = values

    def _draw(self, rng: np.random.Generator) -> np.ndarray:
        if self.batch_shape == ():
            k = int(self._k)
            return self.values[k].copy() if k < len(self.values) else np.zeros(self.shape)
        # a batch: values of shape (T, *batch, dim); each episode reads its own step k (zero after T)
        values = np.broadcast_to(self.values, (len(self.values), *self.shape))
        k = np.minimum(self._k, len(self.values) - 1)
        w = np.take_along_axis(values, k[None, ..., None], axis=0)[0]
        return np.where((self._k < len(self.values))[..., None], w, 0.0)


DISTURBANCE_MODELS: dict[str, type[DisturbanceModel]] = {
    cls.name: cls for cls in (NoDisturbance, Uniform, Constant, Gusts, Sinusoid)
}


def make_disturbance(
    name: str | DisturbanceModel, dim: int = 3, bound: float = 0.1, **kwargs: Any
) -> DisturbanceModel:
    """Build a disturbance model by name (``none``, ``uniform``, ``constant``, ``gusts``, ``sinusoid``)."""
    if isinstance(name, DisturbanceModel):
        return name
    if name not in DISTURBANCE_MODELS:
        raise ValueError(
            f"unknown disturbance model {name!r}; choose one of {sorted(DISTURBANCE_MODELS)} "
            "or pass a DisturbanceModel instance"
        )
    try:
        return DISTURBANCE_MODELS[name](dim=dim, bound=bound, **kwargs)
    except TypeError as err:
        raise ValueError(
            f"disturbance model {name!r}: bad keyword arguments {sorted(kwargs)}: {err}"
        ) from None
