"""The file interface: every array's key and shape, and the :class:`Job` they form.

Inputs are ``actor.w0, actor.b0, ..., critic.w0, ..., s, a, y`` and outputs
``grad.actor.w0, ..., grad.critic.w0, ..., q``: the keys of npz files, of the stream
layout and of the RTL's gradient stores. :func:`param_key` and :func:`parse_key` are the
one place that spells them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .kernel import Layer
from .spec import DesignSpec

NETS = ("actor", "critic")
GRAD = "grad."  # prefix of a parameter's gradient key
_KEY = re.compile(r"(actor|critic)\.([wb])(\d+)")


def param_key(net: str, kind: str, layer: int) -> str:
    """The key of a parameter: ``net.w<layer>`` (weights, out x in) or ``net.b<layer>``."""
    return f"{net}.{kind}{layer}"


def grad_key(net: str, kind: str, layer: int) -> str:
    """The key of a parameter's gradient: ``grad.net.w<layer>`` or ``grad.net.b<layer>``."""
    return GRAD + param_key(net, kind, layer)


@dataclass(frozen=True)
class ParamKey:
    net: str  # "actor" or "critic"
    kind: str  # "w" or "b"
    layer: int
    grad: bool  # the gradient's key (``grad.`` prefix)

    @property
    def is_weight(self) -> bool:
        return self.kind == "w"


def parse_key(key: str) -> ParamKey | None:
    """A parameter or gradient key split into its parts; None for any other key."""
    grad = key.startswith(GRAD)
    m = _KEY.fullmatch(key.removeprefix(GRAD))
    return ParamKey(m[1], m[2], int(m[3]), grad) if m else None


def param_shapes(spec: DesignSpec) -> dict[str, tuple[int, ...]]:
    """Every parameter's key and shape (W is out x in), actor then critic, in stream order."""
    shapes: dict[str, tuple[int, ...]] = {}
    for net, sizes in (("actor", spec.actor_sizes), ("critic", spec.critic_sizes)):
        for i in range(len(sizes) - 1):
            shapes[param_key(net, "w", i)] = (sizes[i + 1], sizes[i])
            shapes[param_key(net, "b", i)] = (sizes[i + 1],)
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
    shapes = {GRAD + k: v for k, v in ins.items() if parse_key(k) is not None}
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
            return [(arrays[param_key(name, "w", i)], arrays[param_key(name, "b", i)])
                    for i in range(depth)]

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
                out[param_key(name, "w", i)] = w
                out[param_key(name, "b", i)] = b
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
