"""Render an episode offscreen to a video (``.mp4``) or a frame strip (``.png``).

    MUJOCO_GL=egl python -m arm.render A --policy scripted --out task_a.mp4
    MUJOCO_GL=egl python -m arm.render A --policy scripted --out task_a.png

``--policy`` is ``scripted`` or a DDPG actor checkpoint ``.npz`` (see :mod:`arm.policy`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from arm.env import ArmRelocateEnv
from arm.policy import load_policy
from arm.tasks import TASK_NAMES, get_task
from generator.contract.errors import CliParser, ConfigError, positive_int, seed_int
from generator.contract.files import atomic_path, check_outputs


def record_episode(
    task: str, policy_spec: str, seed: int, width: int, height: int
) -> tuple[list[np.ndarray], dict[str, object]]:
    """Run one episode with ``policy_spec``; return every frame and the final ``info``."""
    policy = load_policy(policy_spec)
    env = ArmRelocateEnv(task=task, render_mode="rgb_array", width=width, height=height)
    try:
        obs, info = env.reset(seed=seed)
        reset = getattr(policy, "reset", None)
        if callable(reset):
            reset()
        frames = [env.render()]
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy(obs))
            frames.append(env.render())
            done = terminated or truncated
        # Hold the last frame for a second so the final state is visible in videos.
        frames.extend([frames[-1]] * env.metadata["render_fps"])
    finally:
        env.close()
    return [f for f in frames if f is not None], info


def frame_strip(frames: Sequence[np.ndarray], count: int = 6, columns: int = 3) -> np.ndarray:
    """Tile ``count`` evenly spaced frames (first and last included) into a grid image."""
    picks = np.linspace(0, len(frames) - 1, num=min(count, len(frames))).round().astype(int)
    tiles = [frames[i] for i in picks]
    h, w, c = tiles[0].shape
    rows = -(-len(tiles) // columns)
    grid = np.full((rows * h, columns * w, c), 255, dtype=np.uint8)
    for k, tile in enumerate(tiles):
        r, col = divmod(k, columns)
        grid[r * h : (r + 1) * h, col * w : (col + 1) * w] = tile
    return grid


def main(argv: Sequence[str] | None = None) -> int:
    parser = CliParser(prog="python -m arm.render", description=__doc__.splitlines()[0])
    parser.add_argument("task", help=f"one of {', '.join(TASK_NAMES)} (either case)")
    parser.add_argument("--policy", default="scripted", help="'scripted' or a checkpoint path")
    parser.add_argument("--out", required=True, type=Path,
                        help="FILE.mp4 or FILE.png; replaced only once the episode is rendered")
    parser.add_argument("--seed", type=seed_int, default=0, help="a whole number >= 0")
    parser.add_argument("--width", type=positive_int, default=480, help="pixels (>= 1)")
    parser.add_argument("--height", type=positive_int, default=360, help="pixels (>= 1)")
    args = parser.parse_args(argv)
    try:
        task = get_task(args.task).name
    except ValueError as exc:
        parser.error(str(exc))
    suffix = args.out.suffix.lower()
    if suffix not in (".mp4", ".png"):
        parser.error(f"--out must end in .mp4 or .png, got {args.out.name!r}")
    from arm.model import load_model

    vis = load_model().vis.global_
    for name, limit in (("width", vis.offwidth), ("height", vis.offheight)):
        if getattr(args, name) > limit:
            parser.error(f"argument --{name}: at most {limit} pixels (the offscreen framebuffer "
                         f"of the arm model is {vis.offwidth} x {vis.offheight})")
    try:
        if args.out.is_dir():
            raise ConfigError(f"--out {args.out} is a directory")
        if args.policy != "scripted":
            check_outputs([("--out", args.out)], [("--policy", args.policy)])
        frames, info = record_episode(task, args.policy, args.seed, args.width, args.height)
        # the file is replaced only by a complete video or image (never half-written)
        with atomic_path(args.out) as tmp:
            if suffix == ".mp4":
                iio.imwrite(tmp, np.stack(frames), fps=10, codec="libx264", macro_block_size=8)
            else:
                iio.imwrite(tmp, frame_strip(frames))
    except (FileNotFoundError, NotImplementedError, ValueError) as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(
        f"wrote {args.out} ({len(frames)} frames); task {task}, success {info['is_success']}, "
        f"final error {1000 * float(info['r4']):.1f} mm"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
