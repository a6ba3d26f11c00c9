"""Save and load nested training state (dicts, lists, tuples of arrays and scalars) as npz.

No pickle: the nesting is encoded in the keys (``agent.actor.0.1``) and a JSON
description of the structure, so a state file is safe to load and easy to inspect.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from generator.contract.errors import ConfigError
from generator.contract.files import atomic_open
from generator.contract.npzio import BAD_NPZ, read_npz

STRUCTURE = "__structure__"


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _flatten(obj: Any, prefix: str, out: dict[str, np.ndarray]) -> Any:
    if isinstance(obj, dict):
        return {"dict": {k: _flatten(v, _join(prefix, k), out) for k, v in obj.items()}}
    if isinstance(obj, list | tuple):
        kind = "list" if isinstance(obj, list) else "tuple"
        return {kind: [_flatten(v, _join(prefix, str(i)), out) for i, v in enumerate(obj)]}
    if isinstance(obj, np.ndarray):
        out[prefix] = obj
        return {"array": prefix}
    if isinstance(obj, bool | int | float | str) or obj is None:
        return {"value": obj}
    raise TypeError(f"cannot store {type(obj).__name__} at {prefix}")


def _unflatten(desc: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
    if not isinstance(desc, dict) or len(desc) != 1:
        raise ValueError(f"bad structure entry {str(desc)[:60]!r}")
    (kind, value), = desc.items()
    if kind == "dict":
        return {k: _unflatten(v, arrays) for k, v in value.items()}
    if kind == "list":
        return [_unflatten(v, arrays) for v in value]
    if kind == "tuple":
        return tuple(_unflatten(v, arrays) for v in value)
    if kind == "array":
        if value not in arrays:
            raise ValueError(f"the array {value!r} is missing")
        return arrays[value]
    if kind != "value":
        raise ValueError(f"unknown structure kind {kind!r}")
    return value


def save_state(path: str | Path, state: dict[str, Any]) -> None:
    """Write atomically: a reader (or a resumed run) never sees half a file."""
    arrays: dict[str, np.ndarray] = {}
    desc = _flatten(state, "", arrays)
    with atomic_open(path, "wb") as f:
        np.savez(f, **{STRUCTURE: np.array(json.dumps(desc))}, **arrays)


def load_state(path: str | Path, what: str = "state file", bad: str = BAD_NPZ
               ) -> dict[str, Any]:
    """The state saved by :func:`save_state`; anything else (a truncated or foreign file) is a
    ConfigError naming the file and what is wrong with it (``bad`` formatted with ``what``,
    ``path`` and ``reason``)."""
    p = Path(path)
    arrays = read_npz(p, what, bad)
    raw = arrays.pop(STRUCTURE, None)
    if raw is None or raw.shape != () or raw.dtype.kind != "U":
        raise ConfigError(bad.format(what=what, path=p, reason=(
            f"it has no '{STRUCTURE}' entry, so it was not written by pechain's training")))
    try:
        state = _unflatten(json.loads(str(raw)), arrays)
        if not isinstance(state, dict):
            raise ValueError("not a dictionary of state")
    except (ValueError, TypeError, AttributeError) as err:
        raise ConfigError(bad.format(what=what, path=p, reason=f"it is damaged ({err})")
                          ) from None
    return state
