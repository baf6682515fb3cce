"""Frames of a flying quadrotor, drawn with matplotlib from the state alone (any backend, no display).

:class:`QuadRenderer` draws, in a 3-D view whose centre follows the drone:

* the drone's body: its four arms and rotor discs in their true attitude (the body-to-world rotation of
  the state's quaternion), the arms drawn ``drone_scale`` times their real 4 cm so that the drone can be
  seen from a metre away, and its thrust axis (body z) as a short line;
* the target (red cross), the target's path ahead (dashed) and the flown path behind (blue);
* optionally the applied force ``w`` as an arrow from the drone (2 m per N: 0.2 N draws 0.4 m).

The camera looks at the drone from ``elevation`` and ``azimuth`` (degrees, matplotlib's convention), and
the axes span ``camera_distance`` metres on each side of it. ``follow=False`` keeps the view's centre at
``center`` instead (the tests use it to check that the drone moves the right way on screen).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.spatial.transform import Rotation

from gym_quad_adv.crazyflie import CF2X, MOTOR_SIGNS_X, MOTOR_SIGNS_Y
from gym_quad_adv.physics.base import POSITION, QUATERNION

__all__ = ["DRONE_COLOUR", "QuadRenderer"]

#: the colour of the drone's arms (tests find the drone's pixels by it)
DRONE_COLOUR = (0.85, 0.0, 0.45)
_ROTOR_COLOURS = ("tab:orange", "tab:orange", "tab:green", "tab:green")  # front (0, 3) and back (1, 2)
_CIRCLE = np.stack([np.cos(np.linspace(0, 2 * np.pi, 17)), np.sin(np.linspace(0, 2 * np.pi, 17))], axis=1)


class QuadRenderer:
    """Draw frames of shape ``(height, width, 3)``, ``uint8`` (see the module docstring).

    :param width: frame width in pixels.
    :param height: frame height in pixels.
    :param camera_distance: half-width of the view around its centre (m).
    :param drone_scale: how many times larger than life the drone is drawn.
    :param elevation: camera elevation (degrees).
    :param azimuth: camera azimuth (degrees).
    :param follow: centre the view on the drone (``False``: on ``center``).
    :param center: the view's centre when ``follow`` is ``False`` (m).
    :param window: frames are for :meth:`show` in a window (``render_mode="human"``), which needs a display.
    """

    def __init__(
        self,
        width: int = 480,
        height: int = 360,
        camera_distance: float = 1.0,
        drone_scale: float = 4.0,
        elevation: float = 25.0,
        azimuth: float = -60.0,
        follow: bool = True,
        center: Sequence[float] = (0.0, 0.0, 1.0),
        window: bool = False,
    ) -> None:
        if window and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise RuntimeError(
                "render_mode='human' needs a display, and none is set (DISPLAY is empty); use "
                "render_mode='rgb_array' and save the frames (python -m sb3_robust.record_video: an mp4)"
            )
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or int(value) != value or not 16 <= value <= 4096:
                raise ValueError(f"{name} must be an integer number of pixels in [16, 4096], got {value!r}")
        if not (np.isfinite(camera_distance) and camera_distance > 0):
            raise ValueError(f"camera_distance must be a finite distance > 0 (m), got {camera_distance!r}")
        self.width, self.height = int(width), int(height)
        self.camera_distance, self.drone_scale = float(camera_distance), float(drone_scale)
        self.elevation, self.azimuth, self.follow = float(elevation), float(azimuth), bool(follow)
        self.center = np.asarray(center, dtype=np.float64)
        half_arm = CF2X.arm_length / np.sqrt(2.0)
        self._rotors = half_arm * np.stack([MOTOR_SIGNS_X, MOTOR_SIGNS_Y, np.zeros(4)], axis=1)  # body frame
        self._figure = Figure(figsize=(self.width / 100, self.height / 100), dpi=100)
        self._canvas = FigureCanvasAgg(self._figure)
        self._axes = self._figure.add_axes((0, 0, 1, 1), projection="3d")
        self._window: Any = None  # the matplotlib image of show()

    def render(
        self,
        state: np.ndarray,
        target: np.ndarray | None = None,
        path_ahead: np.ndarray | None = None,
        flown: np.ndarray | None = None,
        disturbance: np.ndarray | None = None,
        title: str | None = None,
    ) -> np.ndarray:
        """One frame of the drone at ``state`` (the 13-vector ``[p, v, q, omega]``)."""
        state = np.asarray(state, dtype=np.float64)
        position = state[POSITION]
        rotation = Rotation.from_quat(state[QUATERNION], scalar_first=True).as_matrix()  # per frame
        ax = self._axes
        ax.cla()
        center = position if self.follow else self.center
        d = self.camera_distance
        ax.set_xlim(center[0] - d, center[0] + d)
        ax.set_ylim(center[1] - d, center[1] + d)
        ax.set_zlim(center[2] - d, center[2] + d)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=self.elevation, azim=self.azimuth)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.tick_params(labelsize=7)
        if flown is not None and len(flown) > 1:
            flown = np.asarray(flown)
            ax.plot(flown[:, 0], flown[:, 1], flown[:, 2], color="tab:blue", linewidth=1.2)
        if path_ahead is not None and len(path_ahead) > 1:
            ahead = np.asarray(path_ahead)
            ax.plot(ahead[:, 0], ahead[:, 1], ahead[:, 2], color="tab:red", linestyle="--", linewidth=0.8)
        if target is not None:
            ax.scatter(*np.asarray(target, dtype=np.float64), color="tab:red", marker="x", s=40)
        scale = self.drone_scale
        rotors = position + scale * self._rotors @ rotation.T  # world positions of the four rotors
        for i in range(4):
            ax.plot(*np.stack([position, rotors[i]], axis=1), color=DRONE_COLOUR, linewidth=2.5)
            disc = 0.4 * scale * CF2X.arm_length * np.concatenate([_CIRCLE, np.zeros((17, 1))], axis=1)
            ring = rotors[i] + disc @ rotation.T
            ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color=_ROTOR_COLOURS[i], linewidth=1.5)
        up = position + 1.5 * scale * CF2X.arm_length * rotation[:, 2]
        ax.plot(*np.stack([position, up], axis=1), color="tab:purple", linewidth=1.5)
        if disturbance is not None and np.any(disturbance):
            force = rotation @ np.asarray(disturbance, dtype=np.float64)  # w acts along the body axes
            ax.quiver(*position, *(2.0 * force), color="tab:cyan", linewidth=1.5)
        if title:
            ax.set_title(title, fontsize=9)
        self._canvas.draw()
        return np.asarray(self._canvas.buffer_rgba())[..., :3].copy()

    def show(self, frame: np.ndarray, pause: float) -> None:
        """Show ``frame`` in a matplotlib window (opened on the first call) for ``pause`` seconds."""
        import matplotlib.pyplot as plt

        if self._window is None:
            self._window = plt.imshow(frame)
            plt.axis("off")
        else:
            self._window.set_data(frame)
        plt.pause(pause)

    def close(self) -> None:
        self._figure.clear()
