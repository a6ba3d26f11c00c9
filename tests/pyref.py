"""An independent, deliberately naive implementation of docs/numerics.md in Python ints.

It shares no code with ``generator.contract.numerics`` or ``generator.contract.kernel``: loops over
scalars, Python's unbounded integers and ``fractions.Fraction`` for the tanh
breakpoints. The golden model must agree with it on every bit.
"""

from __future__ import annotations

import math
from fractions import Fraction

from generator.contract.spec import NumericSpec


class PyFixed:
    def __init__(self, n: NumericSpec):
        self.F = n.frac_bits
        self.W = n.int_bits + n.frac_bits
        self.lo = -(2 ** (self.W - 1))
        self.hi = 2 ** (self.W - 1) - 1
        self.nearest = n.rounding == "nearest"
        self.R = Fraction(n.tanh_range)
        self.n = n.tanh_segments
        self.table = [self.quantize(math.tanh(float(self.x(k)))) for k in range(self.n + 1)]

    # scalar contract
    def sat(self, v: int) -> int:
        return min(max(v, self.lo), self.hi)

    def quantize(self, x: float) -> int:
        return self.sat(math.floor(Fraction(x) * 2**self.F + Fraction(1, 2)))

    def mul(self, a: int, b: int) -> int:
        p = a * b
        if self.nearest:
            p += 2 ** (self.F - 1)
        return p // 2**self.F  # Python's // floors, like an arithmetic shift

    def x(self, k: int) -> Fraction:
        return -self.R + k * 2 * self.R / self.n

    def tanh(self, z: int) -> int:
        zf = Fraction(z, 2**self.F)
        if zf >= self.R:
            return self.table[self.n]
        if zf < -self.R:
            return self.table[0]
        k = math.floor((zf + self.R) * self.n / (2 * self.R))
        frac = (zf - self.x(k)) * self.n / (2 * self.R) * 2**self.F
        assert frac.denominator == 1
        t0, t1 = self.table[k], self.table[k + 1]
        return self.sat(t0 + self.mul(t1 - t0, int(frac)))

    def dtanh(self, y: int) -> int:
        return self.sat(2**self.F - self.mul(y, y))

    # vectors and matrices as nested lists
    def dense(self, x: list[int], w: list[list[int]], b: list[int]) -> list[int]:
        return [
            self.sat(b[j] + sum(self.mul(w[j][i], x[i]) for i in range(len(x))))
            for j in range(len(w))
        ]

    def back(self, w: list[list[int]], delta: list[int]) -> list[int]:
        return [
            self.sat(sum(self.mul(w[j][i], delta[j]) for j in range(len(w))))
            for i in range(len(w[0]))
        ]


def _tolist(a) -> list:
    return [[int(v) for v in row] for row in a] if a.ndim == 2 else [int(v) for v in a]


def pyref_job(n: NumericSpec, job) -> dict[str, list]:
    """The whole gradient job, sample by sample, in Python ints."""
    fx = PyFixed(n)
    actor = [(_tolist(w), _tolist(b)) for w, b in job.actor]
    critic = [(_tolist(w), _tolist(b)) for w, b in job.critic]
    S = job.s.shape[1]
    B = job.s.shape[0]
    s = _tolist(job.s)
    a = _tolist(job.a)
    y = _tolist(job.y)

    def fwd(layers, x):
        xs, zs = [], []
        for li, (w, b) in enumerate(layers):
            xs.append(x)
            z = fx.dense(x, w, b)
            zs.append(z)
            x = z if li == len(layers) - 1 else [max(v, 0) for v in z]
        return xs, zs, x

    def bwd(layers, xs, zs, delta, grads):
        for li in range(len(layers) - 1, -1, -1):
            w, _ = layers[li]
            if grads is not None:
                dw, db = grads[li]
                for j in range(len(w)):
                    db[j] += delta[j]
                    for i in range(len(w[0])):
                        dw[j][i] += fx.mul(delta[j], xs[li][i])
            eps = fx.back(w, delta)
            if li == 0:
                return eps
            delta = [e if z > 0 else 0 for e, z in zip(eps, zs[li - 1], strict=True)]
        return None

    def zeros(layers):
        return [([[0] * len(w[0]) for _ in w], [0] * len(w)) for w, _ in layers]

    cg, ag = zeros(critic), zeros(actor)
    q_out = []
    two_over_b = fx.quantize(2 / B)
    minus_inv_b = -fx.quantize(1 / B)
    for bi in range(B):
        xs, zs, q = fwd(critic, s[bi] + a[bi])
        q_out.append(q[0])
        e = fx.sat(fx.mul(fx.sat(q[0] - y[bi]), two_over_b))
        bwd(critic, xs, zs, [e], cg)

        axs, azs, zout = fwd(actor, s[bi])
        mu = [fx.tanh(v) for v in zout]
        cxs, czs, _ = fwd(critic, s[bi] + mu)
        eps_u = bwd(critic, cxs, czs, [minus_inv_b], None)
        delta = [fx.sat(fx.mul(eps_u[S + k], fx.dtanh(mu[k]))) for k in range(len(mu))]
        bwd(actor, axs, azs, delta, ag)

    out: dict[str, list] = {}
    for name, grads in (("actor", ag), ("critic", cg)):
        for li, (dw, db) in enumerate(grads):
            out[f"grad.{name}.w{li}"] = [[fx.sat(v) for v in row] for row in dw]
            out[f"grad.{name}.b{li}"] = [fx.sat(v) for v in db]
    out["q"] = q_out
    return out
