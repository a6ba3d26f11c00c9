"""Run a :class:`~generator.hw.plan.Plan` on a job in Python, PE by PE.

This executes exactly the dataflow the RTL implements -- the same weight taps,
masks, collective sums and gradient updates, in the numeric contract -- so that
``run_plan(plan, job) == golden(spec, job)`` proves the chain computes the kernel
semantics before any Verilog is involved. Bit-for-bit agreement of the RTL with
the golden model then only depends on the templates implementing each PE.
"""

from __future__ import annotations

import numpy as np

from generator.contract import numerics as nx
from generator.contract.layout import Job

from .plan import Collective, Dot, Operand, Pass, Plan, PostOp, WeightTap
from .postops import post_kind


class _State:
    def __init__(self, plan: Plan, job: Job):
        self.plan = plan
        self.n = plan.spec.numeric
        arrays = {k: np.asarray(v, dtype=np.int64) for k, v in job.to_arrays().items()}
        self.params = {k: v for k, v in arrays.items() if k.startswith(("actor.", "critic."))}
        batch = plan.spec.batch
        self.buf: dict[str, np.ndarray] = {
            name: np.zeros((batch, b.length), dtype=np.int64) for name, b in plan.buffers.items()
        }
        self.buf["s"][:] = arrays["s"]
        self.buf["a"][:] = arrays["a"]
        self.buf["y"][:, 0] = arrays["y"]
        self.acc = {st.key: np.zeros((st.rows, st.cols), dtype=np.int64) for st in plan.stores}

    def operand(self, op: Operand, b: int) -> np.ndarray:
        parts = []
        for seg in op:
            if seg.buffer == "":
                parts.append(np.full(seg.length, seg.const, dtype=np.int64))
                continue
            v = self.buf[seg.buffer][b, seg.start : seg.start + seg.length]
            parts.append(np.maximum(v, 0) if seg.relu else v)
        return np.concatenate(parts)

    def tap(self, tap: WeightTap, length: int, inner: int) -> np.ndarray:
        """(length, inner) matrix: the weights a PE reads for stream element l, index j."""
        w = self.params[tap.matrix]
        if tap.by == "row":
            return w[:length, tap.col0 : tap.col0 + inner]
        return w[:inner, tap.col0 : tap.col0 + length].T

    def dot(self, dot: Dot, length: int, b: int) -> np.ndarray:
        x = self.operand(dot.x, b)
        w = self.tap(dot.tap, length, dot.n)
        total = nx.mul(w, x[None, :], self.n).sum(axis=1)
        if dot.bias:
            total = total + self.params[dot.bias][:length]
        return nx.sat(total, self.n)

    def collective(self, c: Collective, v: np.ndarray, b: int) -> None:
        u = np.maximum(v, 0) if c.relu_in else v
        w = self.tap(c.tap, len(v), c.m)  # (L, M)
        total = nx.mul(w, u[:, None], self.n).sum(axis=0)
        if c.bias:
            total = total + self.params[c.bias]
        self.buf[c.out][b] = nx.sat(total, self.n)

    def run_pass(self, p: Pass, b: int) -> None:
        n = self.n
        v = self.dot(p.source, p.length, b) if p.source else np.zeros(p.length, np.int64)
        if p.mask_dot:
            v = np.where(self.dot(p.mask_dot, p.length, b) > 0, v, 0)
        if p.mask_buffer:
            v = np.where(self.buf[p.mask_buffer][b] > 0, v, 0)
        if p.store:
            self.buf[p.store][b] = v
        if p.collective:
            self.collective(p.collective, v, b)
        for o in p.outer_sk:
            self.acc[o.grad] += nx.mul(v[:, None], self.operand(o.x, b)[None, :], n)
        for o in p.outer_ks:
            xs = self.operand(o.x, b)
            self.acc[o.grad] += nx.mul(self.operand(o.d, b)[:, None], xs[None, :], n)
        for bs in p.bias:
            self.acc[bs.grad][:, 0] += v
        for post in p.post:
            self.run_post(post, b)

    def run_post(self, post: PostOp, b: int) -> None:
        kind = post_kind(post.kind)
        ins = [self.buf[name][b] for name in post.ins]
        out = kind.run(ins, post.const, self.n)
        if kind.stores_q:
            self.acc["q"][b, 0] = ins[0][0]
        self.buf[post.out][b] = out
        if post.bias_grad:
            self.acc[post.bias_grad][0] += out


def run_plan(plan: Plan, job: Job) -> dict[str, np.ndarray]:
    """The outputs the chain computes for ``job``, keyed like :func:`golden.output_shapes`."""
    from generator.contract.layout import output_shapes

    st = _State(plan, job)
    for p in plan.passes:
        for b in range(plan.spec.batch):
            st.run_pass(p, b)
    shapes = output_shapes(plan.spec)
    out = {}
    for store in plan.stores:
        value = st.acc[store.key] if store.key == "q" else nx.sat(st.acc[store.key], st.n)
        out[store.key] = value.reshape(shapes[store.key])
    return out
