r"""The Crazyflie 2.0 model: its parameters, derived constants, and the rotor force/torque map.

Both physics backends (pybullet and the vectorized numpy one) take their forces and torques from
:func:`rotor_wrench` and :func:`rotor_drag`, so the model lives in one place.

Frames and conventions
----------------------
Body frame: ``x`` forward, ``y`` left, ``z`` up (FLU); world frame: ``z`` up, gravity ``-g z``.
X configuration, arm length ``L`` at 45 degrees; motor ``i`` sits at ``(L/sqrt2)(sx_i, sy_i, 0)``:

=====  ============  =====================  ================  ======================
motor  position      ``(sx, sy)``           spin (from above)  yaw reaction ``s_i``
=====  ============  =====================  ================  ======================
0      front-right   ``(+1, -1)``           counter-clockwise  ``-1``
1      back-right    ``(-1, -1)``           clockwise          ``+1``
2      back-left     ``(-1, +1)``           counter-clockwise  ``-1``
3      front-left    ``(+1, +1)``           clockwise          ``+1``
=====  ============  =====================  ================  ======================

With ``f_i = K_F rpm_i^2`` along body ``+z``:

.. math::

    \tau_x = \tfrac{L}{\sqrt2}(-f_0 - f_1 + f_2 + f_3), \quad
    \tau_y = \tfrac{L}{\sqrt2}(-f_0 + f_1 + f_2 - f_3), \quad
    \tau_z = K_M \textstyle\sum_i s_i\,rpm_i^2 .

So speeding up the left motors (2, 3) rolls right-side down (positive roll), speeding up the back motors
(1, 2) pitches nose down (positive pitch about ``+y`` in FLU), and speeding up the clockwise motors
(1, 3) yaws counter-clockwise (positive yaw): a propeller's drag torque on the body opposes its spin.

Rotor drag (the Crazyflie identification literature, as in gym-pybullet-drones):
``F_drag = -diag(k_xy, k_xy, k_z) (sum_i omega_i) v_body`` with ``omega_i = 2 pi rpm_i / 60`` in rad/s.

The paper's table prints the inertia as ``1.4e-3`` and ``2.17e-3`` kg m^2: a units slip. The simulator
it used (gym-pybullet-drones' ``cf2x.urdf``) has ``1.4e-5`` and ``2.17e-5``, the values here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["CF2X", "HOVER_RPM", "MAX_RPM", "CrazyflieParams", "rotor_drag", "rotor_wrench"]

MOTOR_SIGNS_X = np.array([1.0, -1.0, -1.0, 1.0])  # sx_i
MOTOR_SIGNS_Y = np.array([-1.0, -1.0, 1.0, 1.0])  # sy_i
YAW_REACTION = np.array([-1.0, 1.0, -1.0, 1.0])  # s_i


@dataclass(frozen=True)
class CrazyflieParams:
    """Physical parameters (SI units; thrust and torque coefficients per RPM^2)."""

    mass: float = 0.027
    arm_length: float = 0.0397
    k_f: float = 3.16e-10
    k_m: float = 7.94e-12
    inertia: tuple[float, float, float] = (1.4e-5, 1.4e-5, 2.17e-5)
    drag_xy: float = 9.1785e-7
    drag_z: float = 10.311e-7
    gravity: float = 9.81
    thrust_to_weight: float = 2.25
    collision_radius: float = 0.06
    collision_height: float = 0.025
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        for name in ("mass", "arm_length", "k_f", "k_m", "gravity", "thrust_to_weight"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"Crazyflie parameter {name} must be a finite number > 0, got {value!r}")
        if len(self.inertia) != 3 or min(self.inertia) <= 0:
            raise ValueError(f"inertia must be three positive principal moments, got {self.inertia!r}")

    @property
    def weight(self) -> float:
        return self.mass * self.gravity

    @property
    def max_rpm(self) -> float:
        """``sqrt(T/W * m g / (4 K_F))``: 21713.714 RPM for the Crazyflie 2.0 (the paper's number)."""
        return float(np.sqrt(self.thrust_to_weight * self.weight / (4 * self.k_f)))

    @property
    def hover_rpm(self) -> float:
        """``sqrt(m g / (4 K_F))``: each motor's speed for thrust equal to weight (about 14475.8 RPM)."""
        return float(np.sqrt(self.weight / (4 * self.k_f)))

    @property
    def inertia_matrix(self) -> np.ndarray:
        return np.diag(self.inertia)

    def scaled(self, mass: float = 1.0, k_f: float = 1.0) -> CrazyflieParams:
        """A copy with mass and thrust coefficient scaled (for model-mismatch tests)."""
        from dataclasses import replace

        return replace(self, mass=self.mass * mass, k_f=self.k_f * k_f)


CF2X = CrazyflieParams()
MAX_RPM = CF2X.max_rpm
HOVER_RPM = CF2X.hover_rpm


def rotor_wrench(rpm: np.ndarray, params: CrazyflieParams = CF2X) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame thrust force and torque of the four rotors.

    :param rpm: motor speeds, shape ``(..., 4)``, in RPM.
    :param params: the drone's parameters; for a batch of drones with their own models (the numpy
        backend's model randomisation), ``k_f`` and ``k_m`` may be arrays of shape ``rpm.shape[:-1]``.
    :return: ``(force, torque)``, each of shape ``(..., 3)``, in N and N m, in the body frame.
    """
    rpm = np.asarray(rpm, dtype=np.float64)
    rpm_sq = rpm * rpm
    k_f = params.k_f
    thrusts = (k_f[..., None] if isinstance(k_f, np.ndarray) else k_f) * rpm_sq
    half_arm = params.arm_length / np.sqrt(2.0)
    force = np.zeros((*rpm.shape[:-1], 3))
    force[..., 2] = thrusts.sum(axis=-1)
    torque = np.stack(
        [
            half_arm * (thrusts * MOTOR_SIGNS_Y).sum(axis=-1),
            -half_arm * (thrusts * MOTOR_SIGNS_X).sum(axis=-1),
            params.k_m * (rpm_sq * YAW_REACTION).sum(axis=-1),
        ],
        axis=-1,
    )
    return force, torque


def rotor_drag(rpm: np.ndarray, velocity_body: np.ndarray, params: CrazyflieParams = CF2X) -> np.ndarray:
    """Rotor drag ``-diag(k_xy, k_xy, k_z) (sum_i omega_i) v_body`` in the body frame, in N."""
    omega_sum = (2 * np.pi / 60.0) * np.sum(np.asarray(rpm, dtype=np.float64), axis=-1, keepdims=True)
    coefficients = np.array([params.drag_xy, params.drag_xy, params.drag_z])
    return -coefficients * omega_sum * np.asarray(velocity_body, dtype=np.float64)
