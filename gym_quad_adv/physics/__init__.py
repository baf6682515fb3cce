"""Physics backends for the Crazyflie: the interface, the state layout, and the backends by name.

``make_backend("pybullet", params=..., drag=...)`` builds one by name. A new backend subclasses
:class:`~gym_quad_adv.physics.base.PhysicsBackend` and joins :data:`BACKENDS` (a name and a factory).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from gym_quad_adv.physics.base import (
    BODY_RATES,
    CONTROL_HZ,
    PHYSICS_HZ,
    POSITION,
    QUATERNION,
    STATE_DIM,
    SUBSTEPS,
    VELOCITY,
    PhysicsBackend,
    make_state,
    reference_substep,
)

__all__ = [
    "BACKENDS",
    "BODY_RATES",
    "CONTROL_HZ",
    "PHYSICS_HZ",
    "POSITION",
    "QUATERNION",
    "STATE_DIM",
    "SUBSTEPS",
    "VELOCITY",
    "PhysicsBackend",
    "make_backend",
    "make_state",
    "reference_substep",
]


def _pybullet(**kwargs: Any) -> PhysicsBackend:
    from gym_quad_adv.physics.pybullet_backend import PyBulletBackend

    return PyBulletBackend(**kwargs)


def _numpy(**kwargs: Any) -> PhysicsBackend:
    from gym_quad_adv.physics.numpy_backend import NumpyBackend

    return NumpyBackend(**kwargs)


def _l2f(**kwargs: Any) -> PhysicsBackend:
    # imported on use: the l2f package is an optional extra (pip install -e .[l2f])
    from gym_quad_adv.physics.l2f_backend import L2FBackend

    return L2FBackend(**kwargs)


#: backend name -> factory taking ``params``, ``drag`` and ``rotor_time_constants`` keywords (``numpy`` and
#: ``l2f`` also take ``num_drones``; ``l2f``, Learning to Fly's own simulator and Crazyflie, takes ``model``)
BACKENDS: dict[str, Callable[..., PhysicsBackend]] = {"pybullet": _pybullet, "numpy": _numpy, "l2f": _l2f}


def make_backend(name: str = "pybullet", **kwargs: Any) -> PhysicsBackend:
    """Build the physics backend ``name`` (one of :data:`BACKENDS`) with ``params`` and ``drag`` keywords."""
    if name not in BACKENDS:
        raise ValueError(f"unknown physics backend {name!r}; choose one of {sorted(BACKENDS)}")
    return BACKENDS[name](**kwargs)
