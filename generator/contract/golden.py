"""The golden model (bit-exact, int64) and the float64 reference of one gradient job.

Both take a :class:`~generator.contract.layout.Job` and return the outputs keyed as the
file interface (:mod:`generator.contract.layout`) names them.
"""

from __future__ import annotations

import numpy as np

from . import numerics as nx
from .kernel import FixedArith, FloatArith, KernelResult, Layer, forward, gradient_job
from .layout import GRAD, Job, param_key
from .spec import DesignSpec


def _result_arrays(result: KernelResult, batch: int) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, grads in (("actor", result.actor_grads), ("critic", result.critic_grads)):
        for i, (dw, db) in enumerate(grads):
            out[GRAD + param_key(name, "w", i)] = dw
            out[GRAD + param_key(name, "b", i)] = db
    out["q"] = result.q.reshape(batch)
    return out


def golden(spec: DesignSpec, job: Job) -> dict[str, np.ndarray]:
    """Bit-exact outputs of the accelerator for a raw job (int64 arrays)."""
    raw = job.map(lambda v: np.asarray(v, dtype=np.int64))
    result = gradient_job(FixedArith(spec.numeric), raw.actor, raw.critic, raw.s, raw.a, raw.y)
    return _result_arrays(result, spec.batch)


def reference(spec: DesignSpec, job: Job, tanh: str = "exact") -> dict[str, np.ndarray]:
    """Float64 outputs of the same computation for a raw job, as floats (not raw)."""
    flt = job.map(lambda v: nx.to_float(v, spec.numeric))
    arith = FloatArith(spec.numeric, tanh)
    result = gradient_job(arith, flt.actor, flt.critic, flt.s, flt.a, flt.y)
    return _result_arrays(result, spec.batch)


def actor_forward(spec: DesignSpec, actor: list[Layer], s: np.ndarray) -> np.ndarray:
    """Golden actor: raw states (B, S) -> raw actions mu(s) (B, A)."""
    return forward(FixedArith(spec.numeric), actor, np.asarray(s, dtype=np.int64), True).output


def critic_forward(
    spec: DesignSpec, critic: list[Layer], s: np.ndarray, a: np.ndarray
) -> np.ndarray:
    """Golden critic: raw (s, a) -> raw Q(s, a) of shape (B,)."""
    u = np.concatenate([np.asarray(s, np.int64), np.asarray(a, np.int64)], axis=1)
    return forward(FixedArith(spec.numeric), critic, u, False).output[:, 0]
