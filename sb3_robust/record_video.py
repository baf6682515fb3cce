"""``python -m sb3_robust.record_video`` / ``sb3-robust-record-video``: an mp4 of a trained agent flying.

rl-zoo3's own recorder writes through moviepy, which caps pillow below this project's pin, so this is a
thin replacement on imageio and imageio-ffmpeg with rl-zoo3's flags and layout::

    python -m sb3_robust.record_video --algo rddpg --env QuadTrack-v0 -f trained_agents -n 480

loads ``<folder>/<algo>/<env>_<exp-id>/<env>.zip`` (``--exp-id 0``: the newest run), flies one episode
of ``--trajectory`` under uniform ``+-bound`` N forces (``--bound 0`` for nominal) with
``render_mode="rgb_array"``, and writes ``-n`` steps (the start frame and one frame per step, so ``n + 1``
frames at 48 per second, fewer if the episode ends first) to
``<output-folder>/<algo>-<env>-step-0-to-step-<n>.mp4`` (default output folder: ``<run>/videos``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path


def main(argv: Sequence[str] | None = None) -> int:
    """Record one episode of a saved agent (see the module docstring); exit status 2 on bad input."""
    import gymnasium as gym

    import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
    from sb3_robust.benchmark import load_policy
    from sb3_robust.evaluation.video import CONTROL_HZ, fly, write_video
    from sb3_robust.zoo.cli import rgb_array_problem
    from sb3_robust.zoo.ship import newest_run

    parser = argparse.ArgumentParser(prog="sb3-robust-record-video", description=__doc__.split("\n\n")[0])
    parser.add_argument("--algo", required=True)
    parser.add_argument("--env", default="QuadTrack-v0")
    parser.add_argument("-f", "--folder", default="logs", help="the log folder (rl-zoo3's layout)")
    parser.add_argument("--exp-id", type=int, default=0, help="run number (0: the newest)")
    parser.add_argument("-n", "--n-timesteps", type=int, default=480, help="steps to record")
    parser.add_argument("-o", "--output-folder", default=None, help="default: <run>/videos")
    parser.add_argument("--trajectory", default="traj1")
    parser.add_argument("--bound", type=float, default=0.2, help="uniform force bound in N (0: nominal)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--load-best", action="store_true", help="record best_model.zip instead")
    args = parser.parse_args(argv)
    try:
        if args.n_timesteps < 1:
            raise ValueError(f"-n/--n-timesteps must be a positive number of steps, got {args.n_timesteps}")
        problem = rgb_array_problem(args.env)
        if problem:
            raise ValueError(problem)
        probe = gym.make(args.env)
        folder = Path(args.folder) / args.algo
        run = folder / f"{args.env}_{args.exp_id}" if args.exp_id > 0 else newest_run(folder, args.env)
        model_path = run / ("best_model.zip" if args.load_best else f"{args.env}.zip")
        if not model_path.is_file():
            raise FileNotFoundError(f"{model_path} does not exist")
        policy = load_policy(f"{args.algo}:{model_path}", probe)[0]
        probe.close()
        out = Path(args.output_folder) if args.output_folder else run / "videos"
        frames = fly(
            {args.algo.upper(): policy}, args.env, args.trajectory, args.bound, args.n_timesteps, args.seed
        )
        name = f"{args.algo}-{args.env}-step-0-to-step-{args.n_timesteps}.mp4"
        path = write_video(frames, out / name, CONTROL_HZ)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"Saving video to {path} ({len(frames)} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
