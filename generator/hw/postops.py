"""The one table of post operations: what each kind computes, in Python and in the RTL.

A post operation runs once per sample at the end of a pass, element-wise on whole
vectors (:class:`~generator.hw.plan.PostOp`). For every kind the table gives its
multipliers per element, the Python operation (the numeric contract, run by the plan
interpreter), the names its inputs take in the templates, the comment the emitted RTL
carries, and whether it uses the full-width product. The Verilog and MaxJ templates
implement each kind in a macro of the same name (``templates/verilog/_post.j2``,
``templates/maxj/_post.j2``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from generator.contract import numerics as nx
from generator.contract.spec import NumericSpec

# (inputs, the PostOp's constant, the format) -> the output vector
PostFn = Callable[[list[np.ndarray], int, NumericSpec], np.ndarray]


@dataclass(frozen=True)
class PostKind:
    name: str
    multipliers: int  # per element
    inputs: tuple[str, ...]  # the inputs' names in the templates, in PostOp.ins order
    comment: str  # the RTL comment: {out} and {a}, {b} (the input buffers) filled in
    wide_product: bool  # reads a full-width product (the P_WIDTH wires)
    stores_q: bool  # its first input is also a result of the job (the q output store)
    run: PostFn


def _critic_error(ins: list[np.ndarray], const: int, n: NumericSpec) -> np.ndarray:
    q, y = ins
    return nx.mul(nx.sat(q - y, n), const, n)


def _tanh(ins: list[np.ndarray], const: int, n: NumericSpec) -> np.ndarray:
    return nx.tanh_pwl(ins[0], n)


def _tanh_grad(ins: list[np.ndarray], const: int, n: NumericSpec) -> np.ndarray:
    eps, mu = ins
    return nx.mul(eps, nx.tanh_deriv(mu, n), n)


def _relu_mask(ins: list[np.ndarray], const: int, n: NumericSpec) -> np.ndarray:
    eps, z = ins
    return np.where(z > 0, eps, 0)


POST_KINDS: dict[str, PostKind] = {k.name: k for k in (
    PostKind("critic_error", 1, ("q", "y"),
             "{out} = mul(sat(q - y), 2/B); q is stored as a result", True, True,
             _critic_error),
    PostKind("tanh", 1, ("z",), "{out} = tanh_pwl({a})", False, False, _tanh),
    PostKind("tanh_grad", 2, ("eps", "mu"), "{out} = mul({a}, sat(1 - mul(mu, mu)))", True,
             False, _tanh_grad),
    PostKind("relu_mask", 0, ("eps", "z"), "{out} = {a} where {b} > 0, else 0", False, False,
             _relu_mask),
)}


def post_kind(name: str) -> PostKind:
    return POST_KINDS[name]


def comment(kind: PostKind, out: str, ins: tuple[str, ...]) -> str:
    src = (*ins, "", "")
    return kind.comment.format(out=out, a=src[0], b=src[1])
