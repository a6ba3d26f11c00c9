"""Policy transfer: a training checkpoint -> C99 for the arm's microcontroller.

The generated ``policy.c`` implements the actor forward pass of the numeric
contract (``docs/numerics.md``) with int32 values and int64 accumulators, from
the checkpoint's master weights quantised exactly as the training backend did;
the C itself is rendered by :mod:`generator.emit.firmware`.
"""

from __future__ import annotations

from pathlib import Path

from generator.contract.errors import ConfigError
from generator.emit import firmware

from .checkpoint import Checkpoint, load_checkpoint
from .nets import quantize_net

__all__ = ["Checkpoint", "export", "load_checkpoint", "render_policy"]


def render_policy(ckpt: Checkpoint) -> dict[str, str]:
    """The generated C files, by name."""
    raw = quantize_net(ckpt.actor, ckpt.spec.numeric)
    described = f"{ckpt.path.name} (task {ckpt.task}, episode {ckpt.episode})"
    return firmware.render_policy(ckpt.spec, raw, described)


def export(checkpoint: str | Path, out_dir: str | Path) -> list[Path]:
    ckpt = load_checkpoint(checkpoint)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, text in render_policy(ckpt).items():
            (out / name).write_text(text)
            written.append(out / name)
        (out / firmware.CONTROL_LOOP).write_bytes(firmware.control_loop())
        written.append(out / firmware.CONTROL_LOOP)
    except OSError as err:
        raise ConfigError(f"cannot write to {out}: {err}") from None
    return written
