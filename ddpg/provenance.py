"""What a run's numbers depend on besides its code and settings: the installation.

The same commit and seed train bit for bit alike in one installation, but not across
installations: MuJoCo 4.0.1 and 4.1.0 give different trajectories from the same actions
(docs/training.md, *Reproducibility*). Every run therefore records the versions it ran with
(:func:`environment_record`, in ``train.json`` and ``evaluation.json``), trains with BLAS
limited to one thread (:func:`single_threaded`), and ends with a hash of its parameters
(:func:`parameter_hash`) that two installations can compare.
"""

from __future__ import annotations

import hashlib
import platform
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from importlib import metadata
from typing import Any

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

#: The installed distributions whose versions a run records (the ones its numbers depend on).
RECORDED_PACKAGES = ("numpy", "mujoco", "gymnasium", "threadpoolctl")


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def blas_record() -> list[dict[str, Any]]:
    """The BLAS/OpenMP libraries numpy loaded: library, version, CPU kernel, threads."""
    keep = ("user_api", "internal_api", "version", "architecture", "threading_layer",
            "num_threads")
    return [{k: lib.get(k) for k in keep} for lib in threadpool_info()]


def environment_record() -> dict[str, Any]:
    """Python, platform, the :data:`RECORDED_PACKAGES` versions and the BLAS in use."""
    return {
        "python": platform.python_version(),
        "implementation": sys.implementation.name,
        "platform": platform.platform(),
        "machine": platform.machine(),
        "packages": {name: _version(name) for name in RECORDED_PACKAGES},
        "blas": blas_record(),
    }


@contextmanager
def single_threaded() -> Iterator[None]:
    """BLAS and OpenMP limited to one thread: the host's float products (the float backend's
    matrix products, the float policy) then do not depend on the machine's core count."""
    with threadpool_limits(limits=1):
        yield


def parameter_hash(nets: dict[str, list[tuple[np.ndarray, np.ndarray]]]) -> str:
    """sha256 over the named networks' float64 weights and biases, in name order."""
    h = hashlib.sha256()
    for name in sorted(nets):
        h.update(name.encode())
        for w, b in nets[name]:
            for a in (w, b):
                arr = np.ascontiguousarray(a, dtype=np.float64)
                h.update(repr(arr.shape).encode())
                h.update(arr.tobytes())
    return h.hexdigest()
