"""The vectorized numpy backend: ``N`` Crazyflies stepped at once with the pybullet backend's model.

Each control step loops :func:`gym_quad_adv.physics.base.reference_substep` ``substeps`` times over the
whole ``(N, 13)`` state array: the same forces (rotor thrust and torque, rotor drag, body-frame
disturbance), the same semi-implicit Euler integration and the same exponential-map attitude update as
the pybullet multibody integrator. ``tests/test_backends.py`` checks the two backends against each other.

With ``num_drones=1`` it is a drop-in single-drone backend for :class:`~gym_quad_adv.quad_track.QuadTrackEnv`
(``backend="numpy"``): arrays then have shapes ``(13,)``, ``(4,)`` and ``(3,)``.
"""

from __future__ import annotations

import numpy as np

from gym_quad_adv.crazyflie import CF2X, CrazyflieParams
from gym_quad_adv.physics.base import (
    PHYSICS_HZ,
    QUATERNION,
    STATE_DIM,
    PhysicsBackend,
    canonical_quaternion,
    reference_substep,
)

__all__ = ["NumpyBackend"]


class NumpyBackend(PhysicsBackend):
    """``num_drones`` drones integrated together in numpy (see the module docstring).

    :param params: the drones' parameters (one set for all).
    :param drag: apply the rotor drag.
    :param num_drones: batch size ``N``; ``1`` gives the single-drone shapes.
    """

    def __init__(self, params: CrazyflieParams = CF2X, drag: bool = True, num_drones: int = 1) -> None:
        super().__init__(params=params, drag=drag)
        if int(num_drones) != num_drones or num_drones < 1:
            raise ValueError(f"num_drones must be a positive integer, got {num_drones!r}")
        self.num_drones = int(num_drones)
        self._single = self.num_drones == 1
        self._state = np.zeros((self.num_drones, STATE_DIM))
        self._state[:, QUATERNION.start] = 1.0

    def _batch(self, array: np.ndarray, width: int, name: str) -> np.ndarray:
        array = np.asarray(array, dtype=np.float64)
        expected = (self.num_drones, width)
        if array.shape == (width,) and self._single:
            array = array[None]
        if array.shape != expected:
            raise ValueError(
                f"{name} must have shape {expected if not self._single else (width,)}, got {array.shape}"
            )
        return array

    def reset(self, state: np.ndarray) -> None:
        state = self._batch(state, STATE_DIM, "state").copy()
        norm = np.linalg.norm(state[:, QUATERNION], axis=-1, keepdims=True)
        if not np.all(np.isfinite(state)) or np.any(norm == 0):
            raise ValueError("the state must be finite with a non-zero quaternion")
        state[:, QUATERNION] /= norm
        self._state = state

    def reset_drones(self, index: np.ndarray, states: np.ndarray) -> None:
        """Put only the drones ``index`` in ``states`` (shape ``(len(index), 13)``), e.g. at auto-reset."""
        states = np.array(states, dtype=np.float64).reshape(-1, STATE_DIM)
        states[:, QUATERNION] /= np.linalg.norm(states[:, QUATERNION], axis=-1, keepdims=True)
        self._state[index] = states

    def step(self, rpm: np.ndarray, w_body: np.ndarray) -> None:
        rpm = self._batch(rpm, 4, "rpm")
        w_body = self._batch(w_body, 3, "w_body")
        state = self._state
        h = 1.0 / PHYSICS_HZ
        for _ in range(self.substeps):
            state = reference_substep(state, rpm, w_body, h, self.params, self.drag)
        self._state = state

    @property
    def state(self) -> np.ndarray:
        state = self._state.copy()
        state[:, QUATERNION] = canonical_quaternion(state[:, QUATERNION])
        return state[0] if self._single else state
