"""What one gradient job computes, written once for two arithmetics.

The structure of DDPG's critic pass and actor pass (``docs/numerics.md``,
"Kernel semantics") lives here and only here. :class:`FixedArith` runs it
bit-exactly on raw int64 values (the golden model); :class:`FloatArith` runs the
same steps in float64 (the reference), so the difference between the two is the
quantisation error alone.

Shapes: a layer's weights are (out, in), activations are (B, features).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from . import numerics as nx
from .spec import NumericSpec

Array = np.ndarray
Layer = tuple[Array, Array]  # (weights (out, in), bias (out,))


class Arith(Protocol):
    """The operations the kernel is built from."""

    def const(self, x: float) -> Array | float: ...
    def dense(self, x: Array, w: Array, b: Array) -> Array: ...
    def grad_weights(self, delta: Array, x: Array) -> tuple[Array, Array]: ...
    def input_error(self, w: Array, delta: Array) -> Array: ...
    def scale(self, a: Array, b: Array | float) -> Array: ...
    def sub(self, a: Array, b: Array) -> Array: ...
    def tanh(self, z: Array) -> Array: ...
    def tanh_deriv(self, y: Array) -> Array: ...


@dataclass(frozen=True)
class FixedArith:
    """The numeric contract on raw int64 values: the golden model's arithmetic."""

    n: NumericSpec

    def const(self, x: float) -> int:
        return nx.quantize_scalar(x, self.n)

    def dense(self, x: Array, w: Array, b: Array) -> Array:
        # z_bj = sat(b_j + sum_i mul(w_ji, x_bi)); products rescaled one by one, summed exactly.
        products = nx.mul(w[None, :, :], x[:, None, :], self.n)
        return nx.sat(b[None, :] + products.sum(axis=2), self.n)

    def grad_weights(self, delta: Array, x: Array) -> tuple[Array, Array]:
        dw = nx.sat(nx.mul(delta[:, :, None], x[:, None, :], self.n).sum(axis=0), self.n)
        db = nx.sat(delta.sum(axis=0), self.n)
        return dw, db

    def input_error(self, w: Array, delta: Array) -> Array:
        return nx.sat(nx.mul(w[None, :, :], delta[:, :, None], self.n).sum(axis=1), self.n)

    def scale(self, a: Array, b: Array | int) -> Array:
        # A lone product that is stored: saturated like every stored value.
        return nx.sat(nx.mul(a, b, self.n), self.n)

    def sub(self, a: Array, b: Array) -> Array:
        return nx.sat(a - b, self.n)

    def tanh(self, z: Array) -> Array:
        return nx.tanh_pwl(z, self.n)

    def tanh_deriv(self, y: Array) -> Array:
        return nx.tanh_deriv(y, self.n)


@dataclass(frozen=True)
class FloatArith:
    """The same steps in float64, without saturation or rounding.

    ``tanh="exact"`` uses the real tanh; ``tanh="pwl"`` interpolates the
    unquantised table at the contract's breakpoints, so it isolates the
    quantisation error from the approximation error.
    """

    n: NumericSpec
    tanh_mode: str = "exact"

    def const(self, x: float) -> float:
        return x

    def dense(self, x: Array, w: Array, b: Array) -> Array:
        return x @ w.T + b[None, :]

    def grad_weights(self, delta: Array, x: Array) -> tuple[Array, Array]:
        return delta.T @ x, delta.sum(axis=0)

    def input_error(self, w: Array, delta: Array) -> Array:
        return delta @ w

    def scale(self, a: Array, b: Array | float) -> Array:
        return a * b

    def sub(self, a: Array, b: Array) -> Array:
        return a - b

    def tanh(self, z: Array) -> Array:
        if self.tanh_mode == "exact":
            return np.tanh(z)
        if self.tanh_mode != "pwl":
            raise ValueError(f"tanh mode must be 'exact' or 'pwl', got {self.tanh_mode!r}")
        r, steps = self.n.tanh_range, self.n.tanh_segments
        knots = -r + np.arange(steps + 1) * (2 * r / steps)
        return np.interp(z, knots, np.tanh(knots))  # holds the end values outside [-R, R]

    def tanh_deriv(self, y: Array) -> Array:
        return 1.0 - y * y


@dataclass
class Trace:
    """Everything a forward pass stored: each layer's input and pre-activation."""

    inputs: list[Array]
    preacts: list[Array]
    output: Array


def forward(arith: Arith, layers: list[Layer], x: Array, out_tanh: bool) -> Trace:
    """ReLU hidden layers, then a tanh (actor) or linear (critic) output layer."""
    inputs, preacts = [], []
    for index, (w, b) in enumerate(layers):
        inputs.append(x)
        z = arith.dense(x, w, b)
        preacts.append(z)
        last = index == len(layers) - 1
        x = z if last else np.maximum(z, 0)
    output = arith.tanh(x) if out_tanh else x
    return Trace(inputs, preacts, output)


def backward(
    arith: Arith,
    layers: list[Layer],
    trace: Trace,
    delta: Array,
    want_grads: bool = True,
    want_input_error: bool = False,
) -> tuple[list[Layer], Array | None]:
    """Propagate the output-layer error ``delta`` back through ``layers``.

    Returns the per-layer (dW, db), input layer first (empty unless ``want_grads``),
    and the error at the network's input (None unless ``want_input_error``).
    """
    grads: list[Layer] = []
    for index in range(len(layers) - 1, -1, -1):
        w, _ = layers[index]
        if want_grads:
            grads.append(arith.grad_weights(delta, trace.inputs[index]))
        if index == 0:
            return grads[::-1], arith.input_error(w, delta) if want_input_error else None
        eps = arith.input_error(w, delta)
        delta = np.where(trace.preacts[index - 1] > 0, eps, 0 * eps)  # ReLU derivative mask
    raise ValueError("a network needs at least one layer")


@dataclass
class KernelResult:
    actor_grads: list[Layer]
    critic_grads: list[Layer]
    q: Array  # (B,) critic output of the critic pass


def gradient_job(
    arith: Arith,
    actor: list[Layer],
    critic: list[Layer],
    s: Array,
    a: Array,
    y: Array,
) -> KernelResult:
    """One job: the critic pass and the actor pass on one parameter snapshot."""
    batch = s.shape[0]

    # Critic pass: regress Q(s, a) to the host's targets y; dL/dq = 2/B (q - y).
    critic_trace = forward(arith, critic, np.concatenate([s, a], axis=1), out_tanh=False)
    q = critic_trace.output[:, 0]
    e = arith.scale(arith.sub(q, y), arith.const(2.0 / batch))
    critic_grads, _ = backward(arith, critic, critic_trace, e[:, None])

    # Actor pass: maximise Q(s, mu(s)), so dL/dq = -1/B; back through the critic to mu.
    actor_trace = forward(arith, actor, s, out_tanh=True)
    mu = actor_trace.output
    through = forward(arith, critic, np.concatenate([s, mu], axis=1), out_tanh=False)
    dq = np.full((batch, 1), -arith.const(1.0 / batch))
    # Only the action columns of the critic's input error are needed, and each column
    # is computed independently, so the first critic layer is sliced to them.
    s_size = s.shape[1]
    to_action = [(critic[0][0][:, s_size:], critic[0][1]), *critic[1:]]
    _, eps_a = backward(arith, to_action, through, dq, want_grads=False, want_input_error=True)
    delta_mu = arith.scale(eps_a, arith.tanh_deriv(mu))
    actor_grads, _ = backward(arith, actor, actor_trace, delta_mu)
    return KernelResult(actor_grads, critic_grads, q)
