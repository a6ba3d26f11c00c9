"""Actor checkpoints: the one module that writes and reads them.

A run's checkpoints are ``<run>/checkpoints/epNNNNN.npz`` (``NNNNN`` the episodes finished), each
a :mod:`ddpg.state` file holding the actor's master weights, the episode, the design TOML the run
was trained with, the task and the training backend.  The trainer writes them
(:func:`save_checkpoint`); evaluation, the firmware export and the arm's ``--policy CKPT`` read
them (:func:`load_checkpoint`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arm.tasks import TASK_NAMES
from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec, spec_from_text
from generator.hw.design import elaborate

from .backends import BACKENDS, FloatBackend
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
    path = checkpoint_path(run_dir, episode)  # (checkpoints/ is created again if it was removed)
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


def _actor(raw: object, spec: DesignSpec, src: str) -> Net:
    """The checkpoint's actor, checked against the design: one (weights, bias) pair per
    layer, of the layer's shapes, real numbers, every one finite."""
    sizes = spec.actor_sizes
    layers = len(sizes) - 1
    if not isinstance(raw, list | tuple) or len(raw) != layers:
        got = len(raw) if isinstance(raw, list | tuple) else type(raw).__name__
        raise ConfigError(f"{src}: the actor has {got} layers; the design {spec.name!r} has "
                          f"{layers} ({' -> '.join(map(str, sizes))})")
    net: Net = []
    for i, layer in enumerate(raw):
        if not isinstance(layer, list | tuple) or len(layer) != 2:
            raise ConfigError(f"{src}: actor layer {i} is not a (weights, bias) pair")
        for name, arr, shape in (("weights", layer[0], (sizes[i + 1], sizes[i])),
                                 ("bias", layer[1], (sizes[i + 1],))):
            if not isinstance(arr, np.ndarray) or arr.dtype.kind not in "fiu":
                kind = arr.dtype if isinstance(arr, np.ndarray) else type(arr).__name__
                raise ConfigError(f"{src}: actor layer {i} {name} are {kind}, not real numbers")
            if arr.shape != shape:
                raise ConfigError(f"{src}: actor layer {i} {name} have shape {arr.shape}; the "
                                  f"design {spec.name!r} needs {shape}")
            bad = np.count_nonzero(~np.isfinite(arr))
            if bad:
                raise ConfigError(f"{src}: actor layer {i} {name} hold {bad} values that are "
                                  "not finite (NaN or infinity): the training diverged; use an "
                                  "earlier checkpoint")
        net.append((np.asarray(layer[0], float), np.asarray(layer[1], float)))
    return net


def load_checkpoint(path: str | Path) -> Checkpoint:
    """A checkpoint, checked completely before anything uses it: its design (validated as
    every config is), the actor's shapes, dtypes and finiteness, the episode, task and
    backend."""
    p = Path(path)
    st = load_state(p, "checkpoint", "{path} is not a pechain actor checkpoint: {reason}")
    missing = [k for k in ("actor", "episode", "design_toml", "task") if k not in st]
    if missing:
        raise ConfigError(f"{p} is not a pechain actor checkpoint: no '{missing[0]}' entry")
    if not isinstance(st["design_toml"], str):
        raise ConfigError(f"{p} is not a pechain actor checkpoint: 'design_toml' is not text")
    spec = spec_from_text(st["design_toml"], source=f"{p} (its design config)")
    elaborate(spec)  # the hardware rules too, as for every config
    src = str(p)
    episode, task = st["episode"], st["task"]
    if not isinstance(episode, int) or isinstance(episode, bool) or episode < 0:
        raise ConfigError(f"{src}: the episode is {episode!r}; a whole number >= 0 is needed")
    if task not in TASK_NAMES:
        raise ConfigError(f"{src}: the task is {task!r}; allowed: {', '.join(TASK_NAMES)}")
    backend = st.get("backend", DEFAULT_BACKEND)
    if backend not in BACKENDS:
        raise ConfigError(f"{src}: the backend is {backend!r}; allowed: {', '.join(BACKENDS)}")
    return Checkpoint(spec, _actor(st["actor"], spec, src), episode, task, p, backend)
