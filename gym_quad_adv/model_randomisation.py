r"""Model randomisation: a new Crazyflie model drawn at every episode's reset, for training.

``QuadTrack-v0``'s ``model_randomisation`` argument (off by default, ``None``) is a dict of ranges. At each
reset the env draws, from its own seeded ``np_random``, uniformly within each range:

============== ======================================================== ===========================
key            what is drawn                                            range of
============== ======================================================== ===========================
``mass``       the mass, ``m = f m_0``                                  factors on the nominal
``inertia``    each diagonal moment apart, ``J_ii = f_i J_ii,0``        factors on the nominal
``thrust``     the thrust coefficient, ``K_F = f K_F,0``                factors on the nominal
``torque``     the yaw torque per newton of thrust, ``K_M / K_F``       factors on the nominal
``rotor_rise`` the rotor's rising time constant ``tau_rise``            seconds
``rotor_fall`` the rotor's falling time constant ``tau_fall``           seconds
============== ======================================================== ===========================

The nominal values are the env's ``params`` (``CF2X`` by default) and ``rotor_time_constants`` (``None``
is ``(0, 0)``, no lag). A key left out keeps its nominal value. ``torque`` scales the yaw moment per
newton, so a drawn ``thrust`` factor scales the yaw torque with the thrust (``K_M = f_thrust f_torque
K_M,0``): a propeller's torque-to-thrust ratio is a property of its shape, while the thrust per command
changes with the battery's voltage, which scales both. The drawn model replaces the simulated drone's
only: the action's map to motor speeds (``action_to_rpm``), the disturbance observer and the controller
keep the nominal model, as on a real drone, where only the nominal model is known. So a drawn mass of
``1.2`` at the nominal hover command ``a = 0`` leaves a vertical acceleration of ``(1 - 1.2) / 1.2 g``.

:data:`CRAZYFLIE_RANGES` are the ranges the environment page recommends, with their sources.
:func:`check_model_randomisation` validates a dict (a ``ValueError`` names the key and the fix), and
:func:`draw_model` draws one model. The draws always take eight uniform numbers from the generator, in
the order of :data:`KEYS` (the inertia three), whichever keys are given, so adding a key does not shift
the others' draws, and the env draws them after the episode's target and start, so the first episode of
a seed starts as the nominal env's does.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from gym_quad_adv.crazyflie import CrazyflieParams

__all__ = ["CRAZYFLIE_RANGES", "FACTOR_KEYS", "KEYS", "ModelDraw", "check_model_randomisation", "draw_model"]

#: the keys of ``model_randomisation``, in the order of their draws
KEYS = ("mass", "inertia", "thrust", "torque", "rotor_rise", "rotor_fall")
#: the keys whose ranges are factors on the nominal value (the others are time constants in seconds)
FACTOR_KEYS = ("mass", "inertia", "thrust", "torque")

#: the recommended ranges for a Crazyflie 2.x (the environment page gives each one's source): each covers
#: our CF2X model, Learning to Fly's identified Crazyflie, and the Crazyflie firmware's or Förster's
#: identification where they give the quantity, with a margin. A plain dict, so that an env's spec can be
#: copied and pickled; an env keeps its own checked copy of the ranges it is given.
CRAZYFLIE_RANGES: dict[str, tuple[float, float]] = {
    "mass": (0.9, 1.2),
    "inertia": (0.6, 1.4),
    "thrust": (0.85, 1.15),
    "torque": (0.15, 1.2),
    "rotor_rise": (0.03, 0.1),
    "rotor_fall": (0.03, 0.3),
}

_EXAMPLE = (
    "such as dict(mass=(0.9, 1.2), inertia=(0.6, 1.4), thrust=(0.85, 1.15), torque=(0.15, 1.2), "
    "rotor_rise=(0.03, 0.1), rotor_fall=(0.03, 0.3)) (gym_quad_adv.model_randomisation.CRAZYFLIE_RANGES)"
)
_NUMBERS = (int, float, np.integer, np.floating)


def _range(key: str, value: Any) -> tuple[float, float]:
    """One key's ``(low, high)``, checked."""
    name = f"model_randomisation[{key!r}]"
    unit = "factors on the nominal value" if key in FACTOR_KEYS else "time constants in seconds"
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ValueError(f"{name} must be a (low, high) pair of {unit}, got {value!r}")
    values = list(value)
    if len(values) != 2 or not all(
        isinstance(v, _NUMBERS) and not isinstance(v, (bool, np.bool_)) for v in values
    ):
        raise ValueError(f"{name} must be a (low, high) pair of {unit} (two numbers), got {value!r}")
    low, high = float(values[0]), float(values[1])
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ValueError(f"{name} = {value!r} has a non-finite bound; give two finite {unit}")
    if low > high:
        raise ValueError(f"{name} = {value!r} has low > high; write it as ({high!r}, {low!r})")
    if key in FACTOR_KEYS and low <= 0:
        raise ValueError(
            f"{name} = {value!r}: a factor on the nominal value must be > 0 (1 is the nominal model); "
            "give a range such as (0.9, 1.1)"
        )
    if key not in FACTOR_KEYS and low < 0:
        raise ValueError(
            f"{name} = {value!r}: a rotor time constant must be >= 0 s (0 is no lag); give a range such "
            "as (0.03, 0.1)"
        )
    return low, high


def check_model_randomisation(value: Any) -> dict[str, tuple[float, float]] | None:
    """``model_randomisation`` as ``{key: (low, high)}`` floats, or ``None``; anything else: ``ValueError``.

    A range with ``low > high``, a non-finite bound, a factor ``<= 0``, a negative time constant, an
    unknown key or a value that is not a pair of numbers is refused with a message naming the key.
    ``{}`` is refused too (it would randomise nothing: pass ``None``).
    """
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ValueError(
            f"model_randomisation must be None (off, the default) or a dict of ranges {_EXAMPLE}; "
            f"got {value!r}"
        )
    unknown = [key for key in value if key not in KEYS]
    if unknown:
        raise ValueError(
            f"model_randomisation has unknown key(s) {unknown}; the keys are {list(KEYS)} ({_EXAMPLE})"
        )
    if not value:
        raise ValueError(
            "model_randomisation={} randomises nothing: pass None to switch it off, or give ranges "
            f"{_EXAMPLE}"
        )
    return {key: _range(key, value[key]) for key in KEYS if key in value}


@dataclass(frozen=True)
class ModelDraw:
    """One episode's drawn model.

    :param params: the simulated drone's parameters (a fresh :class:`~gym_quad_adv.crazyflie.CrazyflieParams`;
        the nominal one is never changed).
    :param rotor_time_constants: ``(rise_s, fall_s)``, or ``None`` where the rotors are not randomised and
        the nominal model has no rotor dynamics.
    :param factors: the drawn factors: ``mass``, ``thrust`` and ``torque`` (floats) and ``inertia`` (three),
        1 for a key left out.
    """

    params: CrazyflieParams
    rotor_time_constants: tuple[float, float] | None
    factors: dict[str, Any]


def draw_model(
    rng: np.random.Generator,
    ranges: Mapping[str, tuple[float, float]],
    params: CrazyflieParams,
    rotor_time_constants: tuple[float, float] | None = None,
) -> ModelDraw:
    """Draw one model from ``ranges`` (checked by :func:`check_model_randomisation`) around the nominal one.

    :param rng: the generator (the env's ``np_random``): eight uniform numbers are taken, whatever the keys.
    :param ranges: ``{key: (low, high)}``.
    :param params: the nominal parameters (the env's ``params``).
    :param rotor_time_constants: the nominal ``(rise_s, fall_s)``, or ``None`` (no lag, ``(0, 0)``).
    """
    u = rng.random(8)  # mass, inertia x3, thrust, torque, rise, fall

    def uniform(key: str, *positions: int) -> list[float]:
        if key not in ranges:
            return [1.0] * len(positions)
        low, high = ranges[key]
        return [low + (high - low) * float(u[i]) for i in positions]

    (mass,), inertia = uniform("mass", 0), uniform("inertia", 1, 2, 3)
    (thrust,), (torque,) = uniform("thrust", 4), uniform("torque", 5)
    drawn = replace(
        params,
        mass=params.mass * mass,
        inertia=tuple(j * f for j, f in zip(params.inertia, inertia, strict=True)),
        k_f=params.k_f * thrust,
        k_m=params.k_m * thrust * torque,
        # the motors' top speed is theirs: max_rpm stays the nominal's, the thrust there scales with K_F
        thrust_to_weight=params.thrust_to_weight * thrust / mass,
    )
    time_constants = rotor_time_constants
    if "rotor_rise" in ranges or "rotor_fall" in ranges:
        rise, fall = rotor_time_constants or (0.0, 0.0)
        if "rotor_rise" in ranges:
            low, high = ranges["rotor_rise"]
            rise = low + (high - low) * float(u[6])
        if "rotor_fall" in ranges:
            low, high = ranges["rotor_fall"]
            fall = low + (high - low) * float(u[7])
        time_constants = (rise, fall)
    factors = {"mass": mass, "inertia": tuple(inertia), "thrust": thrust, "torque": torque}
    return ModelDraw(drawn, time_constants, factors)
