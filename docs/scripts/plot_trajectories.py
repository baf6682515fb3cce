"""Draw Traj (1) and Traj (2) for the docs: ``python docs/scripts/plot_trajectories.py``."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from gym_quad_adv.trajectories import traj1, traj2

OUT = Path(__file__).resolve().parents[1] / "_static" / "quad_track_trajectories.png"


def main() -> None:
    t = np.linspace(0.0, 10.0, 481)
    fig = plt.figure(figsize=(10, 4.2))
    for i, (trajectory, title) in enumerate(
        [(traj1(), "Traj (1): climbing circle"), (traj2(), "Traj (2): figure-eight, altitude change")]
    ):
        position, velocity = trajectory(t)
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        points = ax.scatter(*position.T, c=t, cmap="viridis", s=4)
        ax.plot(*position[:1].T, "ko", ms=5)
        ax.set_title(f"{title}\nspeed {np.linalg.norm(velocity, axis=1).min():.2f} to "
                     f"{np.linalg.norm(velocity, axis=1).max():.2f} m/s")  # fmt: skip
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    fig.colorbar(points, ax=fig.axes, shrink=0.6, pad=0.08, label="t (s); black dot: t = 0")
    fig.savefig(OUT, dpi=110, bbox_inches="tight")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
