r"""The paper's user cost ``c_user`` and its failure penalty, term by term.

.. math::

    c_\text{user} = \underbrace{\alpha\lVert e_p\rVert^2}_{c_p}
        + \underbrace{\beta\lVert e_v\rVert^2}_{c_v}
        + \underbrace{\epsilon\lVert(\phi, \theta, \psi)\rVert^2}_{c_\rho} + c_{tr},
    \qquad
    c_{tr} = \begin{cases} \zeta & \lVert e_p\rVert \ge 5\ \text{m or } |\phi| \ge \pi/2
        \text{ or } |\theta| \ge \pi/2 \\ 0 & \text{otherwise} \end{cases}

with the paper's ``alpha = 10``, ``beta = 1``, ``epsilon = 1``, ``zeta = 1000`` (its appendix), ``e_p`` and
``e_v`` in m and m/s, and roll, pitch, yaw in rad (``R = Rz(yaw) Ry(pitch) Rx(roll)``, pitch in
``[-pi/2, pi/2]``). With that convention the tilt condition ``|roll| >= pi/2 or |pitch| >= pi/2`` is exactly
"the body z axis points sideways or down" (``R_zz = cos(roll) cos(pitch) <= 0``). A state that meets
the condition is a *failure*: the environment ends the episode there (``terminated=True``) with the
penalty in that step's cost. The ``eta^2 ||w||^2`` term of the game is the algorithm's, never added here.

:func:`user_cost` is the one implementation: on plain floats for one state (the environment's step) and
on arrays for a batch (:class:`~gym_quad_adv.vector_env.QuadTrackVecEnv`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["COST_TERMS", "PAPER_COST", "CostWeights", "charge_crash", "user_cost"]

#: the names of the terms, as they appear in ``info`` and in :func:`user_cost`'s result
COST_TERMS = ("cost_position", "cost_velocity", "cost_angle", "cost_penalty", "cost_user")


@dataclass(frozen=True)
class CostWeights:
    """Weights and failure thresholds of ``c_user`` (the defaults are the paper's).

    :param alpha: weight of ``||e_p||^2`` (1/m^2).
    :param beta: weight of ``||e_v||^2`` (s^2/m^2).
    :param epsilon: weight of ``||(roll, pitch, yaw)||^2`` (1/rad^2).
    :param zeta: failure penalty ``c_tr``.
    :param max_position_error: failure when ``||e_p|| >=`` this (m).
    :param max_tilt: failure when ``|roll|`` or ``|pitch| >=`` this (rad).
    """

    alpha: float = 10.0
    beta: float = 1.0
    epsilon: float = 1.0
    zeta: float = 1000.0
    max_position_error: float = 5.0
    max_tilt: float = math.pi / 2

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "epsilon", "zeta", "max_position_error", "max_tilt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"cost weight {name} must be a finite number >= 0, got {value!r}")


#: the paper's weights: alpha = 10, beta = 1, epsilon = 1, zeta = 1000
PAPER_COST = CostWeights()


def user_cost(e_p, e_v, rpy, weights: CostWeights = PAPER_COST) -> dict:
    """Each term of ``c_user``, for one state or a batch of states.

    :param e_p: position error ``p_target - p`` in m: three floats, or an array of shape ``(..., 3)``.
    :param e_v: velocity error ``v_target - v`` in m/s, likewise.
    :param rpy: ``(roll, pitch, yaw)`` in rad, likewise.
    :return: ``cost_position``, ``cost_velocity``, ``cost_angle``, ``cost_penalty``, ``cost_user`` (their
        sum) and ``failure``: floats and a bool for one state, arrays of shape ``(...)`` for a batch.
    """
    ex, ey, ez = _components(e_p)
    vx, vy, vz = _components(e_v)
    roll, pitch, yaw = _components(rpy)
    position_sq = ex * ex + ey * ey + ez * ez
    failure = (
        (position_sq**0.5 >= weights.max_position_error)
        | (abs(roll) >= weights.max_tilt)
        | (abs(pitch) >= weights.max_tilt)
    )
    terms = {
        "cost_position": weights.alpha * position_sq,  # c_p = alpha ||e_p||^2
        "cost_velocity": weights.beta * (vx * vx + vy * vy + vz * vz),  # c_v = beta ||e_v||^2
        "cost_angle": weights.epsilon * (roll * roll + pitch * pitch + yaw * yaw),  # c_rho = eps ||rpy||^2
        "cost_penalty": weights.zeta * failure,  # c_tr = zeta on failure
    }
    terms["cost_user"] = (
        terms["cost_position"] + terms["cost_velocity"] + terms["cost_angle"] + terms["cost_penalty"]
    )
    terms["failure"] = failure
    return terms


def _components(vector):
    """A vector's three components: the floats of a list or tuple, the ``(...)`` slices of an array."""
    if isinstance(vector, (list, tuple)):
        return vector
    return np.moveaxis(np.asarray(vector, dtype=np.float64), -1, 0)


def charge_crash(terms: dict, crashed: np.ndarray, weights: CostWeights = PAPER_COST) -> dict:
    """:func:`user_cost`'s ``terms`` with each ``crashed`` state's replaced by a crash's: a failure charged
    the penalty ``zeta`` alone. A diverged simulation's errors measure the blow-up, not the flight, and its
    squares would overflow the float32 reward."""
    charged = {term: np.where(crashed, 0.0, terms[term]) for term in ("cost_position", "cost_velocity",
                                                                       "cost_angle")}  # fmt: skip
    charged["cost_penalty"] = np.where(crashed, weights.zeta, terms["cost_penalty"])
    charged["cost_user"] = np.where(crashed, weights.zeta, terms["cost_user"])
    charged["failure"] = terms["failure"] | crashed
    return charged
