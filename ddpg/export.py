"""Policy transfer: a training checkpoint -> C99 for the arm's microcontroller.

The generated ``policy.c`` implements the actor forward pass of the numeric
contract (``docs/numerics.md``) with int32 values and int64 accumulators, from
the checkpoint's master weights quantised exactly as the training backend did.
"""

from __future__ import annotations

import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from jinja2 import Environment, FileSystemLoader, StrictUndefined

from generator import __version__
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec, build_spec

from .nets import Net, quantize_net
from .state import load_state

TEMPLATES = Path(__file__).resolve().parent.parent / "templates" / "firmware"
FIRMWARE = Path(__file__).resolve().parent.parent / "firmware"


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
    spec, n = ckpt.spec, ckpt.spec.numeric
    raw = quantize_net(ckpt.actor, n)
    sizes = spec.actor_sizes
    layers = [
        {"n_in": sizes[i], "n_out": sizes[i + 1], "w": w.tolist(), "b": b.tolist(),
         "act": "tanh" if i == len(raw) - 1 else "ReLU"}
        for i, (w, b) in enumerate(raw)
    ]
    env = Environment(loader=FileSystemLoader(TEMPLATES), undefined=StrictUndefined,
                      keep_trailing_newline=True)
    context = {
        "checkpoint": f"{ckpt.path.name} (task {ckpt.task}, episode {ckpt.episode})",
        "spec": spec, "n": n, "numeric": n.describe(), "config_hash": spec.config_hash()[:16],
        "version": __version__, "table": nx.tanh_table(n).tolist(), "layers": layers,
        "r_raw": int(n.tanh_range * n.one),
    }
    return {name: env.get_template(f"{name}.j2").render(**context)
            for name in ("policy.h", "policy.c")}


def export(checkpoint: str | Path, out_dir: str | Path) -> list[Path]:
    ckpt = load_checkpoint(checkpoint)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        written = []
        for name, text in render_policy(ckpt).items():
            (out / name).write_text(text)
            written.append(out / name)
        shutil.copy(FIRMWARE / "control_loop.c", out / "control_loop.c")
        written.append(out / "control_loop.c")
    except OSError as err:
        raise ConfigError(f"cannot write to {out}: {err}") from None
    return written
