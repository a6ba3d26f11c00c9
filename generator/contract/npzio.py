"""The npz file interface: int32 raw arrays under fixed keys, checked against a spec.

A job file written by :func:`save_job` also carries the design it was made for, in two
0-d string arrays (no pickle: ``np.load(..., allow_pickle=False)`` reads them):
``__config_hash__`` (the config hash, as in the design's ``manifest.json``) and ``__spec__``
(the spec as JSON). :func:`load_job` refuses a job whose network or number format differs
from the design it is given (the hardware section -- K, stream width, clock -- does not
change what a job computes, so it is not compared). A file without these entries (made by
another tool) is loaded unchecked.

:func:`read_npz` is the one reader of npz files: anything that is not an npz archive of
plain arrays (a text file, a ``.npy`` array, a truncated archive, pickled objects) is a
:class:`ConfigError` that says what the file is.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .files import atomic_open
from .layout import Job, input_shapes, output_shapes
from .spec import DesignSpec

META_HASH = "__config_hash__"  # the config hash of the design a job was made for
META_SPEC = "__spec__"  # that design's spec, as JSON
META_KEYS = (META_HASH, META_SPEC)  # metadata entries, never arrays of the interface
# what a job's results depend on: the network and the number format, not the hardware
_CONTRACT_KEYS = ("state_size", "action_size", "batch", "actor_hidden", "critic_hidden",
                  "numeric")


def _what_is(p: Path) -> str | None:
    """Why ``p`` is not an npz archive, from its first bytes (None: it looks like one)."""
    with p.open("rb") as f:
        head = f.read(6)
    if not head:
        return "the file is empty"
    if head == b"\x93NUMPY":
        return ("it is a single .npy array (np.save), not an npz archive of named arrays "
                "(np.savez)")
    if head[:2] != b"PK":
        return "it is not an npz archive (a zip of .npy arrays, as np.savez writes)"
    return None


BAD_NPZ = "cannot read {what} {path}: {reason}"


def read_npz(path: str | Path, what: str = "npz file", bad: str = BAD_NPZ
             ) -> dict[str, np.ndarray]:
    """Every array of an npz file, by key; never unpickles anything. A file that cannot be
    read is a ConfigError: ``bad`` formatted with ``what``, ``path`` and ``reason``."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{what} not found: {p}")
    if p.is_dir():
        raise ConfigError(bad.format(what=what, path=p, reason="it is a directory"))
    try:
        reason = _what_is(p)
        if reason is None:
            with np.load(p, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
    except ValueError as err:
        if "pickle" in str(err):
            reason = ("it holds Python objects (pickled data), which are never loaded; "
                      "only plain numeric and string arrays are allowed")
        else:
            reason = f"a damaged array ({err})"
    except (zipfile.BadZipFile, EOFError, zlib.error) as err:
        reason = f"the archive is truncated or damaged ({err})"
    except KeyError as err:
        reason = f"the archive is damaged ({err})"
    except OSError as err:
        reason = err.strerror or str(err)
    raise ConfigError(bad.format(what=what, path=p, reason=reason))


def _check_arrays(
    arrays: dict[str, np.ndarray], expected: dict[str, tuple[int, ...]], spec: DesignSpec, src: str
) -> dict[str, np.ndarray]:
    missing = [k for k in expected if k not in arrays]
    if missing:
        raise ConfigError(
            f"{src}: missing array '{missing[0]}'; expected keys: {', '.join(expected)}"
        )
    unknown = [k for k in arrays if k not in expected]
    if unknown:
        raise ConfigError(
            f"{src}: unknown array {unknown[0]!r}; expected keys: {', '.join(expected)}"
        )
    n = spec.numeric
    out: dict[str, np.ndarray] = {}
    for key, shape in expected.items():
        arr = arrays[key]
        if arr.dtype != np.int32:
            raise ConfigError(f"{src}: '{key}' has dtype {arr.dtype}; raw values must be int32")
        if arr.shape != shape:
            raise ConfigError(f"{src}: '{key}' has shape {arr.shape}; expected {shape}")
        if arr.size and (arr.min() < n.raw_min or arr.max() > n.raw_max):
            raise ConfigError(
                f"{src}: '{key}' holds values outside the {n.width}-bit raw range "
                f"[{n.raw_min}, {n.raw_max}] of {n.describe()}"
            )
        out[key] = arr.astype(np.int64)
    return out


def _split_meta(arrays: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    data = {k: v for k, v in arrays.items() if k not in META_KEYS}
    meta = {k: str(v[()]) if v.shape == () and v.dtype.kind == "U" else None
            for k, v in arrays.items() if k in META_KEYS}
    return data, meta


def _check_made_for(spec: DesignSpec, meta: dict[str, str | None], src: str) -> None:
    if META_SPEC not in meta:
        return  # a file from another tool: not checked (docs/numerics.md)
    try:
        made = json.loads(meta[META_SPEC] or "")
        if not isinstance(made, dict):
            raise ValueError
    except ValueError:
        raise ConfigError(f"{src}: the entry '{META_SPEC}' is damaged (not a spec as JSON); "
                          "make the job again with 'python -m generator inputs CONFIG "
                          "--out FILE'") from None
    mine = spec.to_dict()
    for key in _CONTRACT_KEYS:
        a, b = made.get(key), mine[key]
        if isinstance(a, dict) and isinstance(b, dict):
            sub = next((k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)), None)
            where, a, b = (f"{key}.{sub}", a.get(sub), b.get(sub)) if sub else (key, a, b)
        else:
            where = key
        if a != b:
            made_hash = (meta.get(META_HASH) or "?")[:12]
            raise ConfigError(
                f"{src} was made for design {made.get('name')!r} (config {made_hash}) with "
                f"{where} = {a!r}; this design {spec.name!r} (config "
                f"{spec.config_hash()[:12]}) has {where} = {b!r}; make the job for this "
                "config with 'python -m generator inputs CONFIG --out FILE'")


def load_job(spec: DesignSpec, path: str | Path) -> Job:
    """Read and check an input npz (the design it was made for, keys, shapes, int32 dtype,
    W-bit range)."""
    data, meta = _split_meta(read_npz(path))
    _check_made_for(spec, meta, str(path))
    arrays = _check_arrays(data, input_shapes(spec), spec, str(path))
    return Job.from_arrays(arrays, spec)


def load_outputs(spec: DesignSpec, path: str | Path) -> dict[str, np.ndarray]:
    """Read and check an output npz; extra entries (e.g. cycle counts) are kept apart."""
    arrays, _ = _split_meta(read_npz(path))
    expected = output_shapes(spec)
    core = {k: v for k, v in arrays.items() if k in expected or not k.startswith("cycles")}
    return _check_arrays(core, expected, spec, str(path))


def _write(path: str | Path, arrays: dict[str, np.ndarray],
           meta: dict[str, str] | None = None) -> None:
    # written atomically: a failed or interrupted run leaves no half-written file
    with atomic_open(path, "wb") as f:  # a file object keeps the name exactly as given
        np.savez(f, **{k: np.asarray(v).astype(np.int32) for k, v in arrays.items()},
                 **{k: np.array(v) for k, v in (meta or {}).items()})


def save_job(path: str | Path, job: Job, spec: DesignSpec | None = None) -> None:
    """Write a job; with ``spec``, the file records the design it was made for."""
    meta = None
    if spec is not None:
        meta = {META_HASH: spec.config_hash(),
                META_SPEC: json.dumps(spec.to_dict(), sort_keys=True, separators=(",", ":"))}
    _write(path, job.to_arrays(), meta)


def save_outputs(path: str | Path, outputs: dict[str, np.ndarray]) -> None:
    _write(path, outputs)
