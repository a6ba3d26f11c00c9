"""The npz file interface: int32 raw arrays under fixed keys, checked against a spec."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .layout import Job, input_shapes, output_shapes
from .spec import DesignSpec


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
            f"{src}: unknown array '{unknown[0]}'; expected keys: {', '.join(expected)}"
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


def _read_npz(path: str | Path) -> dict[str, np.ndarray]:
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise ConfigError(f"npz file not found: {p}") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise ConfigError(f"cannot read {p} as an npz file: {err}") from None


def load_job(spec: DesignSpec, path: str | Path) -> Job:
    """Read and check an input npz (keys, shapes, int32 dtype, W-bit range)."""
    arrays = _check_arrays(_read_npz(path), input_shapes(spec), spec, str(path))
    return Job.from_arrays(arrays, spec)


def load_outputs(spec: DesignSpec, path: str | Path) -> dict[str, np.ndarray]:
    """Read and check an output npz; extra entries (e.g. cycle counts) are kept apart."""
    arrays = _read_npz(path)
    expected = output_shapes(spec)
    core = {k: v for k, v in arrays.items() if k in expected or not k.startswith("cycles")}
    return _check_arrays(core, expected, spec, str(path))


def _write(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        with p.open("wb") as f:  # a file object keeps the name exactly as given
            np.savez(f, **{k: np.asarray(v).astype(np.int32) for k, v in arrays.items()})
    except OSError as err:
        raise ConfigError(f"cannot write {p}: {err}") from None


def save_job(path: str | Path, job: Job) -> None:
    _write(path, job.to_arrays())


def save_outputs(path: str | Path, outputs: dict[str, np.ndarray]) -> None:
    _write(path, outputs)
