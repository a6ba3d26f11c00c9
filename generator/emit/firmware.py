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
from generator.contract.spec import DesignSpec

from .templating import firmware_file, template_environment

POLICY_FILES = ("policy.h", "policy.c")
CONTROL_LOOP = "control_loop.c"


def render_policy(spec: DesignSpec, raw_actor: Sequence[tuple[np.ndarray, np.ndarray]],
                  checkpoint: str) -> dict[str, str]:
    """``policy.h`` and ``policy.c``, by name, for the raw actor layers ``[(w, b), ...]``
    (``w`` of shape ``(n_out, n_in)``); ``checkpoint`` describes where the weights came
    from, in the header comment."""
    n = spec.numeric
    sizes = spec.actor_sizes
    layers = [
        {"n_in": sizes[i], "n_out": sizes[i + 1], "w": np.asarray(w).tolist(),
         "b": np.asarray(b).tolist(), "act": "tanh" if i == len(raw_actor) - 1 else "ReLU"}
        for i, (w, b) in enumerate(raw_actor)
    ]
    env = template_environment("firmware", trim=False)
    context = {
        "checkpoint": checkpoint,
        "spec": spec, "n": n, "numeric": n.describe(), "config_hash": spec.config_hash()[:16],
        "version": __version__, "table": nx.tanh_table(n).tolist(), "layers": layers,
        "r_raw": int(n.tanh_range * n.one),
    }
    return {name: env.get_template(f"{name}.j2").render(**context) for name in POLICY_FILES}


def control_loop() -> bytes:
    """``firmware/control_loop.c``, byte for byte."""
    return firmware_file(CONTROL_LOOP)
