"""The golden model (bit-exact, int64) and the float64 reference of one gradient job.

A :class:`Job` holds one minibatch and one parameter snapshot as raw values; the
flat ``dict`` form with keys ``actor.w0, actor.b0, ..., critic.w0, ..., s, a, y``
(inputs) and ``grad.actor.w0, ..., grad.critic.w0, ..., q`` (outputs) is the file
interface shared with the RTL cosimulation and outside tools.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import numerics as nx
from .kernel import FixedArith, FloatArith, KernelResult, Layer, forward, gradient_job
from .spec import DesignSpec


def layer_keys(net: str, depth: int, prefix: str = "") -> list[str]:
    """``[prefix]net.w0, net.b0, net.w1, ...`` for a network of ``depth`` layers."""
    return [f"{prefix}{net}.{kind}{i}" for i in range(depth) for kind in ("w", "b")]


def param_shapes(spec: DesignSpec) -> dict[str, tuple[int, ...]]:
    """Every parameter's key and shape (W is out x in), actor then critic, in stream order."""
    shapes: dict[str, tuple[int, ...]] = {}
    for net, sizes in (("actor", spec.actor_sizes), ("critic", spec.critic_sizes)):
        for i in range(len(sizes) - 1):
            shapes[f"{net}.w{i}"] = (sizes[i + 1], sizes[i])
            shapes[f"{net}.b{i}"] = (sizes[i + 1],)
    return shapes


def input_shapes(spec: DesignSpec) -> dict[str, tuple[int, ...]]:
    """Every input array's key and shape, in stream order."""
    shapes = param_shapes(spec)
    shapes["s"] = (spec.batch, spec.state_size)
    shapes["a"] = (spec.batch, spec.action_size)
    shapes["y"] = (spec.batch,)
    return shapes


def output_shapes(spec: DesignSpec) -> dict[str, tuple[int, ...]]:
    """Every output array's key and shape."""
    ins = input_shapes(spec)
    shapes = {f"grad.{k}": v for k, v in ins.items() if k.startswith(("actor.", "critic."))}
    shapes["q"] = (spec.batch,)
    return shapes


@dataclass(frozen=True)
class Job:
    """One gradient job: a parameter snapshot and a minibatch (raw int64 or float64)."""

    actor: list[Layer]
    critic: list[Layer]
    s: np.ndarray
    a: np.ndarray
    y: np.ndarray

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], spec: DesignSpec) -> Job:
        def net(name: str, depth: int) -> list[Layer]:
            return [(arrays[f"{name}.w{i}"], arrays[f"{name}.b{i}"]) for i in range(depth)]

        return cls(
            actor=net("actor", len(spec.actor_sizes) - 1),
            critic=net("critic", len(spec.critic_sizes) - 1),
            s=arrays["s"],
            a=arrays["a"],
            y=arrays["y"],
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name, layers in (("actor", self.actor), ("critic", self.critic)):
            for i, (w, b) in enumerate(layers):
                out[f"{name}.w{i}"] = w
                out[f"{name}.b{i}"] = b
        out.update(s=self.s, a=self.a, y=self.y)
        return out

    def map(self, fn: Callable[[np.ndarray], np.ndarray]) -> Job:
        """The same job with ``fn`` applied to every array (e.g. raw -> float)."""
        return Job(
            actor=[(fn(w), fn(b)) for w, b in self.actor],
            critic=[(fn(w), fn(b)) for w, b in self.critic],
            s=fn(self.s),
            a=fn(self.a),
            y=fn(self.y),
        )


def _result_arrays(result: KernelResult, batch: int) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for name, grads in (("actor", result.actor_grads), ("critic", result.critic_grads)):
        for i, (dw, db) in enumerate(grads):
            out[f"grad.{name}.w{i}"] = dw
            out[f"grad.{name}.b{i}"] = db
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
