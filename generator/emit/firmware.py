"""Firmware C for the arm's microcontroller: ``policy.h`` / ``policy.c`` and the control loop.

``policy.c`` implements the actor forward pass of the numeric contract
(``docs/numerics.md``) with int32 values and int64 accumulators, from raw (quantised)
actor weights; ``control_loop.c`` is a static file of ``firmware/`` that calls it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from generator import __version__
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.files import comment_text
from generator.contract.spec import DesignSpec

from .templating import firmware_file, template_environment

POLICY_FILES = ("policy.h", "policy.c")
CONTROL_LOOP = "control_loop.c"
HOST_BOARD = "host_board.c"  # the board_* hooks on a host, for the bit-exactness check


def _check_raw(spec: DesignSpec, raw_actor: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
    """Every table the C will hold: the design's shapes, integers in the W-bit range."""
    n, sizes = spec.numeric, spec.actor_sizes
    if len(raw_actor) != len(sizes) - 1:
        raise ConfigError(f"the actor has {len(raw_actor)} layers; design {spec.name!r} has "
                          f"{len(sizes) - 1}")
    for i, (w, b) in enumerate(raw_actor):
        for name, arr, shape in (("weights", w, (sizes[i + 1], sizes[i])),
                                 ("bias", b, (sizes[i + 1],))):
            arr = np.asarray(arr)
            if arr.shape != shape:
                raise ConfigError(f"actor layer {i} {name} have shape {arr.shape}; design "
                                  f"{spec.name!r} needs {shape}")
            if arr.dtype.kind not in "iu" or (arr.size and (
                    arr.min() < n.raw_min or arr.max() > n.raw_max)):
                raise ConfigError(f"actor layer {i} {name} are not raw {n.width}-bit values "
                                  f"of {n.describe()}")


def render_policy(spec: DesignSpec, raw_actor: Sequence[tuple[np.ndarray, np.ndarray]],
                  checkpoint: str) -> dict[str, str]:
    """``policy.h`` and ``policy.c``, by name, for the raw actor layers ``[(w, b), ...]``
    (``w`` of shape ``(n_out, n_in)``); ``checkpoint`` describes where the weights came
    from, in the header comment."""
    _check_raw(spec, raw_actor)
    n = spec.numeric
    sizes = spec.actor_sizes
    layers = [
        {"n_in": sizes[i], "n_out": sizes[i + 1], "w": np.asarray(w).tolist(),
         "b": np.asarray(b).tolist(), "act": "tanh" if i == len(raw_actor) - 1 else "ReLU"}
        for i, (w, b) in enumerate(raw_actor)
    ]
    env = template_environment("firmware", trim=False)
    context = {
        "checkpoint": comment_text(checkpoint),  # a file name: anything but '/' and NUL
        "spec": spec, "n": n, "numeric": n.describe(), "config_hash": spec.config_hash()[:16],
        "version": __version__, "table": nx.tanh_table(n).tolist(), "layers": layers,
        "r_raw": int(n.tanh_range * n.one),
    }
    return {name: env.get_template(f"{name}.j2").render(**context) for name in POLICY_FILES}


def control_loop() -> bytes:
    """``firmware/control_loop.c``, byte for byte."""
    return firmware_file(CONTROL_LOOP)


def host_board() -> bytes:
    """``firmware/host_board.c``: the ``board_*`` hooks for a host build, byte for byte."""
    return firmware_file(HOST_BOARD)
