r"""Target trajectories in closed form, with analytic velocities, vectorized over a leading batch.

Every target is a *sum of sines* per axis,

.. math::

    p(t) = c + r\,t + \sum_{k} a_k \odot \sin(\omega_k t + \varphi_k), \qquad
    \dot p(t) = r + \sum_k a_k \odot \omega_k \odot \cos(\omega_k t + \varphi_k),

with per-axis centre ``c``, drift rate ``r``, amplitudes ``a_k``, angular frequencies ``omega_k`` (rad/s)
and phases ``phi_k``. The family holds the paper's two evaluation curves, hover points and the random
training targets, so a batch of any of them is one :class:`Trajectory` with parameters of shape
``(N, K, 3)``.

=================  =========================================================================  ==========
name               ``p(t)`` (m), ``Omega = 2 pi / 10 s``                                      ``p(0)``
=================  =========================================================================  ==========
``traj1``          climbing circle: ``(cos(Omega t) - 1, sin(Omega t), 1 + 0.1 t)``            ``(0,0,1)``
``traj2``          figure-eight with altitude change:                                          ``(0,0,1)``
                   ``(sin(Omega t), 0.5 sin(2 Omega t), 1.5 - 0.5 cos(Omega t))``
``hover``          the point ``(0, 0, 1)``                                                     ``(0,0,1)``
``random``         :func:`random_trajectories`: hover points and random smooth curves          random
=================  =========================================================================  ==========

Traj (1) and Traj (2) are shown only as figures in the paper; these are our closed-form stand-ins with a
10 s period (the default episode), a top speed of about 0.6 to 0.9 m/s, and a climb of 1 m.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

__all__ = [
    "OMEGA",
    "TRAJECTORIES",
    "Trajectory",
    "hover",
    "make_trajectory",
    "random_trajectories",
    "traj1",
    "traj2",
]

#: angular frequency of Traj (1) and Traj (2): one lap in 10 s
OMEGA = 2 * np.pi / 10.0


@dataclass(frozen=True, eq=False)
class Trajectory:
    """``p(t) = center + rate t + sum_k amplitude_k sin(frequency_k t + phase_k)`` per axis.

    :param center: ``(..., 3)`` offset ``c`` in m.
    :param rate: ``(..., 3)`` constant drift ``r`` in m/s.
    :param amplitude: ``(..., K, 3)`` amplitudes ``a_k`` in m.
    :param frequency: ``(..., K, 3)`` angular frequencies ``omega_k`` in rad/s.
    :param phase: ``(..., K, 3)`` phases ``phi_k`` in rad.
    :param name: a label.

    The leading ``...`` is the batch shape (``()`` for a single trajectory). Times ``t`` broadcast
    against it: a single trajectory evaluated at ``t`` of shape ``(T,)`` gives ``(T, 3)``; a batch of
    ``N`` at ``t`` of shape ``(N,)`` gives ``(N, 3)``, and at ``(T, N)`` gives ``(T, N, 3)``.
    """

    center: np.ndarray
    rate: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray
    name: str = "trajectory"

    def __post_init__(self) -> None:
        for field in ("center", "rate", "amplitude", "frequency", "phase"):
            value = np.asarray(getattr(self, field), dtype=np.float64)
            if not np.all(np.isfinite(value)) or value.shape[-1:] != (3,):
                raise ValueError(
                    f"trajectory {field} must be finite with a last axis of 3, got {value.shape}"
                )
            object.__setattr__(self, field, value)
        sines = np.broadcast_shapes(self.amplitude.shape, self.frequency.shape, self.phase.shape)
        if len(sines) < 2:
            raise ValueError("amplitude, frequency and phase need shape (..., K, 3)")
        batch = np.broadcast_shapes(self.center.shape[:-1], self.rate.shape[:-1], sines[:-2])
        object.__setattr__(self, "amplitude", np.broadcast_to(self.amplitude, (*batch, *sines[-2:])))
        object.__setattr__(self, "frequency", np.broadcast_to(self.frequency, (*batch, *sines[-2:])))
        object.__setattr__(self, "phase", np.broadcast_to(self.phase, (*batch, *sines[-2:])))
        object.__setattr__(self, "center", np.broadcast_to(self.center, (*batch, 3)))
        object.__setattr__(self, "rate", np.broadcast_to(self.rate, (*batch, 3)))

    @classmethod
    def _trusted(
        cls,
        center: np.ndarray,
        rate: np.ndarray,
        amplitude: np.ndarray,
        frequency: np.ndarray,
        phase: np.ndarray,
        name: str,
    ) -> Trajectory:
        """Build from float arrays already of matching shapes, skipping the checks (an internal fast path)."""
        self = object.__new__(cls)
        # the dataclass is frozen against users; its fields live in __dict__ like any attribute
        self.__dict__.update(
            center=center, rate=rate, amplitude=amplitude, frequency=frequency, phase=phase, name=name
        )
        return self

    @property
    def batch_shape(self) -> tuple[int, ...]:
        return self.center.shape[:-1]

    def _angle(self, t: np.ndarray) -> np.ndarray:
        return self.frequency * np.asarray(t, dtype=np.float64)[..., None, None] + self.phase

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Target position in m (world frame) at time(s) ``t`` in s."""
        t = np.asarray(t, dtype=np.float64)
        return (
            self.center + self.rate * t[..., None] + np.sum(self.amplitude * np.sin(self._angle(t)), axis=-2)
        )

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """Target velocity in m/s: the analytic derivative of :meth:`position`."""
        return self.rate + np.sum(self.amplitude * self.frequency * np.cos(self._angle(t)), axis=-2)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """Target acceleration in m/s^2 (for feedforward and plots)."""
        return -np.sum(self.amplitude * self.frequency**2 * np.sin(self._angle(t)), axis=-2)

    def __call__(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(position, velocity)`` at ``t``."""
        return self.position(t), self.velocity(t)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(position, velocity)`` at the times ``t``: :meth:`position` and :meth:`velocity` in one pass."""
        t = np.asarray(t, dtype=np.float64)
        angle = self.frequency * t[..., None, None] + self.phase
        position = self.center + self.rate * t[..., None] + np.sum(self.amplitude * np.sin(angle), axis=-2)
        velocity = self.rate + np.sum(self.amplitude * self.frequency * np.cos(angle), axis=-2)
        return position, velocity

    def table(self, t: np.ndarray) -> list:
        """``(position, velocity)`` at the 1-D times ``t``, as one flat list of 6 floats per time.

        Row ``k`` is ``[p_x, p_y, p_z, v_x, v_y, v_z]`` at ``t[k]``, stored at ``6 k`` to ``6 k + 5``: a
        single trajectory gives a list of ``6 T`` floats, a batch of ``N`` gives ``N`` such lists. It is the
        formula of :meth:`sample` arranged for numpy's cost, which here is per call rather than per element
        (the environment evaluates its target with it, a chunk of steps at a time):

        * the cosines are sines a quarter turn ahead, ``cos(x) = sin(x + pi / 2)``, so one ``sin`` of the
          stacked angles ``[omega t + phi, omega t + phi + pi / 2]`` gives both;
        * one matrix product weights them (``a_k`` onto the position columns, ``a_k omega_k`` onto the
          velocity columns), batched over ``N`` instead of a sum over the short axis of ``K`` sines;
        * ``[c + r t, r]`` is added, and one flat ``tolist`` per trajectory is cheaper than nested rows.
        """
        if len(self.batch_shape) > 1:
            raise ValueError(f"table() needs a single trajectory or a 1-D batch, got {self.batch_shape}")
        terms = self.__dict__.get("_table_terms")
        if terms is None:  # built once per trajectory
            terms = self.__dict__["_table_terms"] = self._build_table_terms()  # frozen: via __dict__
        frequency, phase, weights, slope, offset = terms
        t = np.asarray(t, dtype=np.float64)[:, None]  # (T, 1)
        rows = np.sin(t * frequency + phase) @ weights + (t * slope + offset)  # (..., T, 6)
        return rows.reshape(*self.batch_shape, -1).tolist()

    def _build_table_terms(self) -> tuple[np.ndarray, ...]:
        """:meth:`table`'s constants: stacked frequencies and phases ``(..., 1, 6K)``, the weights
        ``(..., 6K, 6)``, and the rows' slope ``[r, 0]`` and offset ``[c, r]`` ``(..., 1, 6)``."""
        parent = self.__dict__.get("_split_from")
        if parent is not None:  # one of a split batch: views of the batch's terms
            batch_terms, index = parent
            return tuple(term[index] for term in batch_terms)
        batch, count = self.batch_shape, self.amplitude.shape[-2] * 3
        frequency = self.frequency.reshape(*batch, 1, count)
        phase = self.phase.reshape(*batch, 1, count)
        rows, axes = np.arange(count), np.arange(count) % 3
        weights = np.zeros((*batch, 2 * count, 6))
        weights[..., rows, axes] = self.amplitude.reshape(*batch, count)  # sin -> position
        weights[..., count + rows, 3 + axes] = (self.amplitude * self.frequency).reshape(*batch, count)
        zeros = np.zeros_like(self.rate)
        return (
            np.concatenate([frequency, frequency], axis=-1),
            np.concatenate([phase, phase + np.pi / 2], axis=-1),  # the cosines' quarter turn
            weights,
            np.concatenate([self.rate, zeros], axis=-1)[..., None, :],
            np.concatenate([self.center, self.rate], axis=-1)[..., None, :],
        )

    def split(self) -> list[Trajectory]:
        """The trajectories of a 1-D batch, as single ones (views of this batch's arrays)."""
        if len(self.batch_shape) != 1:
            raise ValueError(f"split() needs a 1-D batch, got batch shape {self.batch_shape}")
        fields = zip(self.center, self.rate, self.amplitude, self.frequency, self.phase, strict=True)
        singles = [Trajectory._trusted(*values, self.name) for values in fields]
        terms = self.__dict__.get("_table_terms")
        if terms is not None:  # a single's table() slices the batch's terms instead of building its own
            for index, single in enumerate(singles):
                single.__dict__["_split_from"] = (terms, index)
        return singles

    def repeat(self, n: int) -> Trajectory:
        """A batch of ``n`` copies of a single trajectory (for batched rollouts)."""
        if self.batch_shape != ():
            raise ValueError(
                f"repeat() needs a single trajectory, this one has batch shape {self.batch_shape}"
            )
        b = (int(n),)
        return Trajectory(
            np.broadcast_to(self.center, (*b, 3)),
            np.broadcast_to(self.rate, (*b, 3)),
            np.broadcast_to(self.amplitude, (*b, *self.amplitude.shape)),
            np.broadcast_to(self.frequency, (*b, *self.frequency.shape)),
            np.broadcast_to(self.phase, (*b, *self.phase.shape)),
            self.name,
        )

    def __getitem__(self, index: int) -> Trajectory:
        """The ``index``-th trajectory of a batch."""
        if self.batch_shape == ():
            raise IndexError("a single trajectory cannot be indexed")
        return Trajectory(
            self.center[index], self.rate[index], self.amplitude[index], self.frequency[index],
            self.phase[index], self.name,
        )  # fmt: skip


def traj1(
    radius: float = 1.0, omega: float = OMEGA, altitude: float = 1.0, climb_rate: float = 0.1
) -> Trajectory:
    """Traj (1): a climbing circle ``(R (cos(w t) - 1), R sin(w t), z0 + c t)``, from ``(0, 0, z0)``."""
    return Trajectory(
        center=[-radius, 0.0, altitude],
        rate=[0.0, 0.0, climb_rate],
        amplitude=[[radius, radius, 0.0]],
        frequency=[[omega, omega, 0.0]],
        phase=[[np.pi / 2, 0.0, 0.0]],
        name="traj1",
    )


def traj2(
    width: float = 1.0, height: float = 0.5, omega: float = OMEGA, altitude: float = 1.0, climb: float = 1.0
) -> Trajectory:
    """Traj (2): a figure-eight ``(A sin(w t), B sin(2 w t), z0 + H (1 - cos(w t)) / 2)`` from ``(0, 0, z0)``.

    ``A`` is ``width``, ``B`` ``height`` and ``H`` ``climb``.
    """
    return Trajectory(
        center=[0.0, 0.0, altitude + climb / 2],
        rate=[0.0, 0.0, 0.0],
        amplitude=[[width, height, climb / 2], [0.0, 0.0, 0.0]],
        frequency=[[omega, 2 * omega, omega], [0.0, 0.0, 0.0]],
        phase=[[0.0, 0.0, -np.pi / 2], [0.0, 0.0, 0.0]],
        name="traj2",
    )


def hover(point: np.ndarray = (0.0, 0.0, 1.0)) -> Trajectory:
    """A hover point: ``p(t) = point``, ``v(t) = 0``."""
    zeros = np.zeros((1, 3))
    return Trajectory(np.asarray(point, dtype=np.float64), np.zeros(3), zeros, zeros, zeros, name="hover")


def random_trajectories(
    rng: np.random.Generator,
    n: int | None = None,
    hover_probability: float = 0.25,
    components: int = 3,
) -> Trajectory:
    r"""The training distribution: hover points and random smooth curves.

    Each target draws its centre from ``x, y ~ U(-0.5, 0.5)`` m and ``z ~ U(1, 2)`` m. With probability
    ``hover_probability`` it is a hover point there. Otherwise it adds ``components`` sines per axis
    with amplitudes ``U(0, 0.6)`` m (x, y) and ``U(0, 0.25)`` m (z), angular frequencies ``U(0.2, 1.2)``
    rad/s and phases ``U(0, 2 pi)``, plus a climb rate ``r_z ~ U(-0.05, 0.1)`` m/s. Speeds stay below
    about 2 m/s (typically 0.5 m/s), like Traj (1) and (2).

    :param rng: the generator (the env passes its seeded ``np_random``).
    :param n: batch size; ``None`` for a single trajectory.
    """
    if not 0.0 <= hover_probability <= 1.0:
        raise ValueError(f"hover_probability must be in [0, 1], got {hover_probability!r}")
    shape = () if n is None else (int(n),)
    k = int(components)
    # one draw of 5 + 9 k uniforms per target, mapped onto the ranges above
    u = rng.random((*shape, 5 + 9 * k))
    moving = (u[..., 4] >= hover_probability)[..., None]
    center = u[..., 0:3] + _CENTER_LOW
    rate = (u[..., 3:4] * 0.15 - 0.05) * _Z_AXIS * moving
    sines = u[..., 5:].reshape(*shape, 3, k, 3) * _SINE_SCALE + _SINE_LOW
    amplitude = sines[..., 0, :, :] * moving[..., None]
    return Trajectory._trusted(center, rate, amplitude, sines[..., 1, :, :], sines[..., 2, :, :], "random")


_CENTER_LOW = np.array([-0.5, -0.5, 1.0])
_Z_AXIS = np.array([0.0, 0.0, 1.0])
_SINE_SCALE = np.array([[[0.6, 0.6, 0.25]], [[1.0, 1.0, 1.0]], [[2 * np.pi, 2 * np.pi, 2 * np.pi]]])
_SINE_LOW = np.array([[[0.0, 0.0, 0.0]], [[0.2, 0.2, 0.2]], [[0.0, 0.0, 0.0]]])


@cache
def _named(name: str) -> Trajectory:
    # a Trajectory's arrays are read-only views, so one shared instance per name is safe
    return {"traj1": traj1, "traj2": traj2, "hover": hover}[name]()


#: the names ``make_trajectory`` (and the env's ``trajectory`` argument) accepts
TRAJECTORIES = ("random", "traj1", "traj2", "hover")


def make_trajectory(name: str | Trajectory, rng: np.random.Generator | None = None) -> Trajectory:
    """A trajectory by name (one of :data:`TRAJECTORIES`), or ``name`` itself if it is a ``Trajectory``."""
    if isinstance(name, Trajectory):
        return name
    if name == "random":
        return random_trajectories(rng if rng is not None else np.random.default_rng())
    if name in ("traj1", "traj2", "hover"):
        return _named(name)
    raise ValueError(f"unknown trajectory {name!r}; choose one of {list(TRAJECTORIES)} or pass a Trajectory")
