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

:func:`user_cost` is vectorized over leading batch dimensions; :func:`user_cost_scalar` is the same
formula on plain floats (the environment's per-step path), and the tests check that they agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["COST_TERMS", "PAPER_COST", "CostWeights", "user_cost", "user_cost_scalar"]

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


def user_cost(
    e_p: np.ndarray, e_v: np.ndarray, rpy: np.ndarray, weights: CostWeights = PAPER_COST
) -> dict[str, np.ndarray]:
    """Each term of ``c_user`` for batches of states.

    :param e_p: position error ``p_target - p``, shape ``(..., 3)``, m.
    :param e_v: velocity error ``v_target - v``, shape ``(..., 3)``, m/s.
    :param rpy: ``(roll, pitch, yaw)``, shape ``(..., 3)``, rad.
    :return: ``cost_position``, ``cost_velocity``, ``cost_angle``, ``cost_penalty``, ``cost_user`` (their
        sum) and the boolean ``failure``, each of shape ``(...)``.
    """
    e_p, e_v, rpy = (np.asarray(x, dtype=np.float64) for x in (e_p, e_v, rpy))
    position_sq = np.sum(e_p * e_p, axis=-1)
    failure = (
        (np.sqrt(position_sq) >= weights.max_position_error)
        | (np.abs(rpy[..., 0]) >= weights.max_tilt)
        | (np.abs(rpy[..., 1]) >= weights.max_tilt)
    )
    terms = {
        "cost_position": weights.alpha * position_sq,
        "cost_velocity": weights.beta * np.sum(e_v * e_v, axis=-1),
        "cost_angle": weights.epsilon * np.sum(rpy * rpy, axis=-1),
        "cost_penalty": np.where(failure, weights.zeta, 0.0),
    }
    terms["cost_user"] = (
        terms["cost_position"] + terms["cost_velocity"] + terms["cost_angle"] + terms["cost_penalty"]
    )
    terms["failure"] = failure
    return terms


def user_cost_scalar(
    e_p: tuple[float, float, float] | list[float],
    e_v: tuple[float, float, float] | list[float],
    rpy: tuple[float, float, float] | list[float],
    weights: CostWeights = PAPER_COST,
) -> tuple[float, float, float, float, float, bool]:
    """:func:`user_cost` for one state, on plain floats.

    :return: ``(cost_position, cost_velocity, cost_angle, cost_penalty, cost_user, failure)``.
    """
    ex, ey, ez = e_p
    vx, vy, vz = e_v
    roll, pitch, yaw = rpy
    position_sq = ex * ex + ey * ey + ez * ez
    failure = (
        math.sqrt(position_sq) >= weights.max_position_error
        or abs(roll) >= weights.max_tilt
        or abs(pitch) >= weights.max_tilt
    )
    cost_position = weights.alpha * position_sq
    cost_velocity = weights.beta * (vx * vx + vy * vy + vz * vz)
    cost_angle = weights.epsilon * (roll * roll + pitch * pitch + yaw * yaw)
    cost_penalty = weights.zeta if failure else 0.0
    total = cost_position + cost_velocity + cost_angle + cost_penalty
    return cost_position, cost_velocity, cost_angle, cost_penalty, total, failure
