"""Actor checkpoints: the one module that writes and reads them.

A run's checkpoints are ``<run>/checkpoints/epNNNNN.npz`` (``NNNNN`` the episodes finished), each
a :mod:`ddpg.state` file holding the actor's master weights, the episode, the design TOML the run
was trained with, the task and the training backend.  The trainer writes them
(:func:`save_checkpoint`); evaluation, the firmware export and the arm's ``--policy CKPT`` read
them (:func:`load_checkpoint`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec, build_spec

from .backends import FloatBackend
from .nets import Net
from .state import load_state, save_state

CHECKPOINT_DIR = "checkpoints"  # under the run directory
DEFAULT_BACKEND = FloatBackend.name  # of a checkpoint that does not record its backend


def checkpoint_path(run_dir: str | Path, episode: int) -> Path:
    """Where the checkpoint after ``episode`` finished episodes goes."""
    return Path(run_dir) / CHECKPOINT_DIR / f"ep{episode:05d}.npz"


def run_checkpoints(run_dir: str | Path) -> list[Path]:
    """A run's checkpoint files, oldest first."""
    return sorted((Path(run_dir) / CHECKPOINT_DIR).glob("ep*.npz"))


def save_checkpoint(run_dir: str | Path, episode: int, actor: Net, design_toml: str, task: str,
                    backend: str) -> Path:
    """Write the checkpoint after ``episode`` finished episodes; return its path."""
    path = checkpoint_path(run_dir, episode)
    save_state(path, {"actor": actor, "episode": episode, "design_toml": design_toml,
                      "task": task, "backend": backend})
    return path


@dataclass
class Checkpoint:
    spec: DesignSpec
    actor: Net
    episode: int
    task: str
    path: Path
    backend: str = DEFAULT_BACKEND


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
    return Checkpoint(spec, actor, int(st["episode"]), str(st["task"]), p,
                      str(st.get("backend", DEFAULT_BACKEND)))
