"""Watch policies fly: the same episode for each, rendered side by side, written as mp4 or GIF.

``python -m sb3_robust.evaluation.video controller rddpg:trained_agents/rddpg/QuadTrack-v0_1/QuadTrack-v0.zip
--trajectory traj1 --bound 0.2 --out docs/_static/fly_traj1.gif`` flies one episode of Traj (1) under the
same i.i.d. uniform forces for every policy (one force sequence drawn from ``--seed`` and replayed through
the channel's ``disturbance_sequence`` reset option, and the same start), renders each with
``render_mode="rgb_array"``, labels each with ``PIL.ImageDraw`` and writes the frames side by side.
``.gif`` goes through pillow, ``.mp4`` through imageio-ffmpeg. Policy specs are the benchmark's
(``controller``, ``algo:path.zip``, ...).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from gym_quad_adv.physics import CONTROL_HZ
from sb3_robust.evaluation.protocol import make_env_for

__all__ = ["CONTROL_HZ", "fly", "main", "write_video"]


def fly(
    policies: dict[str, Any],
    env_id: str = "QuadTrack-v0",
    trajectory: str = "traj1",
    bound: float = 0.2,
    steps: int = 480,
    seed: int = 0,
    every: int = 1,
    env_kwargs: dict[str, Any] | None = None,
) -> list[np.ndarray]:
    """One episode per policy on common random numbers; frames every ``every`` steps, side by side.

    A policy whose episode ends early keeps its last frame until the others end.
    """
    if steps < 1 or every < 1:
        raise ValueError(f"steps and every must be positive, got steps={steps}, every={every}")
    forces = np.random.default_rng(seed).uniform(-bound, bound, size=(steps, 3)) if bound > 0 else None
    columns: list[list[np.ndarray]] = []
    for label, policy in policies.items():
        env = make_env_for(  # as many stacked frames as the policy reads
            [policy], gym.make, env_id, render_mode="rgb_array", trajectory=trajectory, **(env_kwargs or {})
        )
        options = {} if forces is None else {"disturbance_sequence": forces}
        obs, _ = env.reset(seed=seed, options=options)
        frames = [_labelled(env.render(), label)]
        for k in range(1, steps + 1):
            action, _ = policy.predict(obs, deterministic=True)
            obs, _, terminated, truncated, _ = env.step(action)
            if k % every == 0 or terminated or truncated:
                frames.append(_labelled(env.render(), label))
            if terminated or truncated:
                break
        env.close()
        columns.append(frames)
    length = max(len(c) for c in columns)
    return [np.concatenate([c[min(i, len(c) - 1)] for c in columns], axis=1) for i in range(length)]


#: the label's font: pillow's own (no font file to find), about the height of a 11 pt label at 100 dpi
LABEL_SIZE = 15


def _labelled(frame: np.ndarray, label: str) -> np.ndarray:
    """The frame with the policy's name written in black in its top-left corner (``PIL.ImageDraw``)."""
    from PIL import Image, ImageDraw, ImageFont

    image = Image.fromarray(np.ascontiguousarray(frame[..., :3], dtype=np.uint8))
    ImageDraw.Draw(image).text((8, 5), label, fill=(0, 0, 0), font=ImageFont.load_default(LABEL_SIZE))
    return np.asarray(image)


def write_video(frames: Sequence[np.ndarray], path: str | Path, fps: float) -> Path:
    """Write ``frames`` to ``path``: ``.gif`` (pillow) or ``.mp4`` (imageio-ffmpeg)."""
    import imageio.v2 as imageio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".gif":
        imageio.mimsave(path, list(frames), duration=1000.0 / fps, loop=0)
    elif path.suffix == ".mp4":
        with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=8) as writer:
            for frame in frames:
                writer.append_data(frame)
    else:
        raise ValueError(f"write_video writes .gif or .mp4, got {path.name!r}")
    return path


def main(argv: Sequence[str] | None = None) -> None:
    from sb3_robust.evaluation.policy_specs import parse_policies

    parser = argparse.ArgumentParser(prog="python -m sb3_robust.evaluation.video", description=__doc__)
    parser.add_argument("policies", nargs="+", help="policy specs, as for python -m sb3_robust.benchmark")
    parser.add_argument("--env", default="QuadTrack-v0")
    parser.add_argument("--trajectory", default="traj1")
    parser.add_argument("--bound", type=float, default=0.2, help="uniform force bound in N (0: nominal)")
    parser.add_argument("--seconds", type=float, default=10.0, help="episode length to fly (s)")
    parser.add_argument(
        "--every", type=int, default=2, help=f"keep every n-th frame ({CONTROL_HZ} control steps per s)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"), help="per policy"
    )
    parser.add_argument("--out", default="runs/video/fly.gif", help=".gif or .mp4")
    args = parser.parse_args(argv)
    probe = gym.make(args.env)
    policies = {label: models[0] for label, models in parse_policies(args.policies, probe).items()}
    probe.close()
    steps = round(args.seconds * CONTROL_HZ)
    env_kwargs = {"render_size": tuple(args.size)}
    frames = fly(policies, args.env, args.trajectory, args.bound, steps, args.seed, args.every, env_kwargs)
    path = write_video(frames, args.out, fps=CONTROL_HZ / args.every)
    print(f"wrote {path}: {len(frames)} frames of {frames[0].shape[1]}x{frames[0].shape[0]}")


if __name__ == "__main__":
    main()
