"""Policies that can drive the environment: the scripted controller or a trained actor.

A policy is a callable ``obs -> action`` (float arrays of length ``OBS_SIZE`` and ``ACTION_SIZE``)
with an optional ``reset()`` called at the start of every episode.

Trained actors are checkpoint files whose format belongs to the trainer, not to this package, so
the arm only defines the hook: a *checkpoint loader* is a callable ``path -> policy``, found
through the Python entry point group :data:`LOADER_GROUP` (the DDPG trainer registers
``ddpg.policy:load_actor_policy`` there) or registered at run time with
:func:`register_checkpoint_loader`.  A loader raises ``ValueError`` for a file it cannot load as
a policy for this environment (``generator.contract.errors.ConfigError`` is one).  If no loader is
installed the error says so rather than running something that only looks like the trained
policy.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path
from typing import Protocol

import numpy as np

from arm.scripted import ScriptedController


class Policy(Protocol):
    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


#: ``path -> policy``; raises ``ValueError`` for a file that is not a checkpoint it can load.
CheckpointLoader = Callable[[Path], Callable[[np.ndarray], np.ndarray]]

SCRIPTED = "scripted"
#: The entry point group of checkpoint loaders (``name = "module:function"``).
LOADER_GROUP = "pechain.policies"

_REGISTERED: dict[str, CheckpointLoader] = {}


def register_checkpoint_loader(name: str, loader: CheckpointLoader) -> None:
    """Install ``loader`` under ``name`` (replacing an entry point of the same name)."""
    _REGISTERED[name] = loader


def checkpoint_loaders() -> tuple[dict[str, CheckpointLoader], list[str]]:
    """The installed loaders by name (registered ones, then entry points in name order), and
    a description of every entry point that could not be imported."""
    loaders = dict(_REGISTERED)
    broken: list[str] = []
    for ep in sorted(entry_points(group=LOADER_GROUP), key=lambda ep: ep.name):
        if ep.name in loaders:
            continue
        try:
            loaders[ep.name] = ep.load()
        except ImportError as exc:
            broken.append(f"{ep.name} = {ep.value!r}: {exc}")
    return loaders, broken


def load_checkpoint(path: Path) -> Callable[[np.ndarray], np.ndarray]:
    """Load a trained actor checkpoint as an ``obs -> action`` callable.

    Every installed loader is tried in turn; the first that accepts the file wins.

    Raises:
        NotImplementedError: if no checkpoint loader is installed.
        ValueError: if ``path`` is not an actor checkpoint (a
            ``generator.contract.errors.ConfigError``) or
            its actor does not fit this environment's observation and action sizes (the first
            loader's error when none accepts the file).
    """
    loaders, broken = checkpoint_loaders()
    if not loaders:
        why = f" ({'; '.join(broken)})" if broken else ""
        raise NotImplementedError(
            f"cannot load actor checkpoint {str(path)!r}: no checkpoint loader is installed "
            f"(entry point group {LOADER_GROUP!r}, e.g. the DDPG trainer's "
            f"ddpg.policy:load_actor_policy){why}; "
            f"use --policy {SCRIPTED} for the scripted controller"
        )
    first: ValueError | None = None
    for loader in loaders.values():
        try:
            return loader(path)
        except ValueError as exc:
            first = first or exc
    assert first is not None
    raise first


def load_policy(spec: str) -> Policy:
    """``"scripted"`` -> a fresh :class:`ScriptedController`; otherwise an actor checkpoint path.

    Raises:
        FileNotFoundError: if ``spec`` is neither ``"scripted"`` nor an existing file.
        NotImplementedError, ValueError: from :func:`load_checkpoint`.
    """
    if spec == SCRIPTED:
        return ScriptedController()
    path = Path(spec)
    if not path.is_file():
        raise FileNotFoundError(
            f"policy {spec!r} is neither {SCRIPTED!r} nor an existing checkpoint file"
        )
    return load_checkpoint(path)
