"""Policy transfer: a training checkpoint -> C99 for the arm's microcontroller.

The generated ``policy.c`` implements the actor forward pass of the numeric
contract (``docs/numerics.md``) with int32 values and int64 accumulators, from
the checkpoint's master weights quantised exactly as the training backend did;
the C itself is rendered by :mod:`generator.emit.firmware`.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec, build_spec
from generator.emit import firmware

from .nets import Net, quantize_net
from .state import load_state


@dataclass
class Checkpoint:
    spec: DesignSpec
    actor: Net
    episode: int
    task: str
    path: Path


def load_checkpoint(path: str | Path) -> Checkpoint:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"checkpoint not found: {p}")
    try:
        st = load_state(p)
        spec = build_spec(tomllib.loads(st["design_toml"]), source=f"{p} (design)")
        actor = [(np.asarray(w, float), np.asarray(b, float)) for w, b in st["actor"]]
    except (OSError, ValueError, KeyError) as err:
        raise ConfigError(f"{p} is not a pechain actor checkpoint: {err}") from None
    return Checkpoint(spec, actor, int(st["episode"]), str(st["task"]), p)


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
