"""The hardware plan: the PE chain of one design, as data.

One :class:`Plan` drives every consumer -- the Verilog emitter, the cycle model,
the plan interpreter that checks the dataflow against the golden model, and the
report. Nothing downstream re-derives the architecture.

The chain is a set of *passes*. A pass streams over one layer dimension of one
sample in groups of K elements per cycle (``ceil(L/K)`` cycles per sample):

- its *source* is a distributive PE: each cycle it forms K dot products over a
  vector known in full at the start (forward: rows of W; backward: columns of W);
- its *consumers* take the K streamed values in the same cycles: a collective PE
  accumulating all M outputs of the next layer, outer-product PEs accumulating the
  weight gradients over the minibatch, and bias-gradient accumulators;
- *post* operations turn the pass's all-at-once outputs into the next pass's known
  input (the critic error, tanh, tanh', ReLU masks).

Passes of different samples overlap: a pass starts sample b as soon as every pass
it reads from has finished sample b, so the chain is a pipeline over the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from generator.contract.errors import ConfigError
from generator.contract.layout import grad_key, param_key, param_shapes
from generator.contract.numerics import quantize_scalar
from generator.contract.spec import DesignSpec

from .pipeline import PassTiming, pass_timing
from .postops import post_kind

# --- operands ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """A slice of a per-sample buffer (or a constant), optionally through ReLU."""

    buffer: str  # buffer name, or "" for a constant
    start: int
    length: int
    relu: bool = False
    const: int = 0  # raw value of every element when buffer == ""


Operand = tuple[Segment, ...]  # concatenation of segments: one known vector per sample


def operand_len(op: Operand) -> int:
    return sum(seg.length for seg in op)


# --- pass parts ----------------------------------------------------------------------------


@dataclass(frozen=True)
class WeightTap:
    """How a PE reads weights for stream element l and inner index j.

    ``by == "row"``: W[l, col0 + j] (forward rows, backward collective);
    ``by == "col"``: W[j, col0 + l] (backward rows of W^T, forward collective).
    """

    matrix: str  # "actor.w1"
    by: str
    col0: int = 0


@dataclass(frozen=True)
class Dot:
    """Distributive PE: K dot products of length N over a known operand per cycle."""

    tap: WeightTap
    x: Operand
    bias: str | None  # bias vector key ("critic.b0") added to each dot, forward only

    @property
    def n(self) -> int:
        return operand_len(self.x)


@dataclass(frozen=True)
class Collective:
    """Collective PE: out[m] = sat(bias[m] + sum_l mul(W(l, m), v_l)) over the whole stream."""

    tap: WeightTap
    m: int
    out: str  # buffer written with the M outputs when the sample's stream ends
    bias: str | None
    relu_in: bool  # forward: the stream carries pre-activations, the layer reads ReLU(z)


@dataclass(frozen=True)
class OuterStreamKnown:
    """dW[l, i] += mul(v_l, x_i): the streamed error times a known input vector."""

    grad: str  # "grad.critic.w0"
    x: Operand


@dataclass(frozen=True)
class OuterKnownStream:
    """dW[m, l] += mul(d_m, x_l): a known error vector times the stream-indexed input."""

    grad: str
    d: Operand
    x: Operand  # indexed by the stream element l


@dataclass(frozen=True)
class BiasStream:
    """db[l] += v_l."""

    grad: str


@dataclass(frozen=True)
class PostOp:
    """An element-wise operation on all-at-once vectors, run once per sample at pass end.

    ``kind`` names an entry of :data:`generator.hw.postops.POST_KINDS` (critic_error,
    tanh, tanh_grad, relu_mask), which says what it computes. ``bias_grad`` (optional)
    accumulates ``out`` into an output-layer bias gradient.
    """

    kind: str
    ins: tuple[str, ...]  # buffer names read for the sample
    out: str
    length: int
    bias_grad: str | None = None
    const: int = 0  # critic_error: raw 2/B

    def __post_init__(self) -> None:
        kind = post_kind(self.kind)  # an unknown kind is a plan bug
        assert len(self.ins) == len(kind.inputs), (self.kind, self.ins)

    @property
    def multipliers(self) -> int:
        return post_kind(self.kind).multipliers * self.length


@dataclass
class Pass:
    """One stage of the PE chain (see the module docstring)."""

    name: str
    net: str  # "critic", "actor" or "through" (the critic evaluated at mu(s))
    length: int  # L: stream elements per sample
    k: int = 1
    source: Dot | None = None  # None: the stream only indexes an outer product
    mask_dot: Dot | None = None  # fused forward dot whose z > 0 masks the source
    mask_buffer: str | None = None  # stored pre-activation whose z > 0 masks the source
    store: str | None = None  # buffer that keeps the streamed values
    collective: Collective | None = None
    outer_sk: list[OuterStreamKnown] = field(default_factory=list)
    outer_ks: list[OuterKnownStream] = field(default_factory=list)
    bias: list[BiasStream] = field(default_factory=list)
    post: list[PostOp] = field(default_factory=list)
    deps: tuple[str, ...] = ()
    # another pass reads the collective's outputs from their buffer (else only this pass's
    # post operation reads them, as they leave the PE, and the buffer is not written)
    collective_stored: bool = True

    @property
    def groups(self) -> int:
        return math.ceil(self.length / self.k)

    @property
    def timing(self) -> PassTiming:
        """The stage numbers of the pass's PEs and post operations
        (:mod:`generator.hw.pipeline`)."""
        return pass_timing(self)

    @property
    def core_latency(self) -> int:
        """Cycles from issuing a sample's last group until its PE results are stored."""
        return self.timing.core

    @property
    def latency(self) -> int:
        """Cycles from issuing a sample's last group until the sample is done."""
        return self.timing.latency

    def multiplier_groups(self) -> dict[str, int]:
        """Multipliers instantiated by each PE of the pass."""
        out: dict[str, int] = {}
        if self.source:
            out["source"] = self.k * self.source.n
        if self.mask_dot:
            out["mask_dot"] = self.k * self.mask_dot.n
        if self.collective:
            out["collective"] = self.k * self.collective.m
        for o in self.outer_sk:
            out[f"outer {o.grad}"] = self.k * operand_len(o.x)
        for o in self.outer_ks:
            out[f"outer {o.grad}"] = self.k * operand_len(o.d)
        for p in self.post:
            if p.multipliers:
                out[f"post {p.kind}"] = p.multipliers
        return out

    @property
    def multipliers(self) -> int:
        return sum(self.multiplier_groups().values())

    def multiplications_per_sample(self) -> int:
        """Products this pass really needs per sample (partial last groups excluded)."""
        total = 0
        if self.source:
            total += self.length * self.source.n
        if self.mask_dot:
            total += self.length * self.mask_dot.n
        if self.collective:
            total += self.length * self.collective.m
        total += sum(self.length * operand_len(o.x) for o in self.outer_sk)
        total += sum(self.length * operand_len(o.d) for o in self.outer_ks)
        total += sum(p.multipliers for p in self.post)
        return total


@dataclass(frozen=True)
class Buffer:
    """A per-sample vector held for the whole job: B x length words of W bits."""

    name: str
    length: int
    owner: str  # pass name, or "batch" for the minibatch inputs


@dataclass(frozen=True)
class GradStore:
    """An output accumulator array, scanned out in output-key order."""

    key: str  # output key: "grad.actor.w0", ..., "q"
    rows: int
    cols: int
    k: int  # group size of the updates
    by_col: bool  # updates arrive as column groups (rows x k terms) instead of row groups
    terms: int  # number of products or values summed into one element over the job
    owner: str  # pass that drives the updates


@dataclass
class Plan:
    spec: DesignSpec
    passes: list[Pass]
    buffers: dict[str, Buffer]
    stores: list[GradStore]  # in output order

    @property
    def width(self) -> int:
        return self.spec.numeric.width

    def pass_named(self, name: str) -> Pass:
        return next(p for p in self.passes if p.name == name)

    @property
    def multipliers(self) -> int:
        return sum(p.multipliers for p in self.passes)

    @property
    def multiplications_per_job(self) -> int:
        return self.spec.batch * sum(p.multiplications_per_sample() for p in self.passes)

    @property
    def param_words(self) -> int:
        return sum(math.prod(s) for k, s in param_shapes(self.spec).items())

    @property
    def batch_words(self) -> int:
        sp = self.spec
        return sp.batch * (sp.state_size + sp.action_size + 1)

    @property
    def result_words(self) -> int:
        return sum(st.rows * st.cols for st in self.stores)


# --- building ------------------------------------------------------------------------------


def _seg(buffer: str, length: int, start: int = 0, relu: bool = False) -> Segment:
    return Segment(buffer, start, length, relu)


@dataclass
class _Builder:
    spec: DesignSpec
    passes: list[Pass] = field(default_factory=list)
    buffers: dict[str, Buffer] = field(default_factory=dict)
    grads: dict[str, GradStore] = field(default_factory=dict)

    def buffer(self, name: str, length: int, owner: str) -> str:
        self.buffers[name] = Buffer(name, length, owner)
        return name

    def grad(self, key: str, rows: int, cols: int, k: int, by_col: bool, terms: int, owner: str):
        self.grads[key] = GradStore(key, rows, cols, k, by_col, terms, owner)

    # Forward: a distributive PE streams layer i's outputs, a collective PE consumes them
    # for layer i+1, whose all-at-once outputs feed the next distributive PE, and so on.
    def forward(self, net: str, wnet: str, sizes: tuple[int, ...], x0: Operand, skip_last: bool):
        """Returns (z buffer per layer output index, output buffer or None)."""
        n = len(sizes) - 1
        z: dict[int, str] = {}
        known = x0
        i = 0
        while i < n:
            if skip_last and i == n - 1:
                break  # the through-critic's output is never needed, only its masks
            name = f"{net}_fwd{i + 1}"
            p = Pass(name, net, sizes[i + 1])
            p.source = Dot(WeightTap(param_key(wnet, "w", i), "row"), known,
                           param_key(wnet, "b", i))
            z[i + 1] = p.store = self.buffer(f"{net}.z{i + 1}", sizes[i + 1], name)
            self.passes.append(p)
            if i + 1 < n and not (skip_last and i + 1 == n - 1):
                out = self.buffer(f"{net}.z{i + 2}", sizes[i + 2], name)
                p.collective = Collective(
                    WeightTap(param_key(wnet, "w", i + 1), "col"), sizes[i + 2], out,
                    param_key(wnet, "b", i + 1),
                    relu_in=True,
                )
                z[i + 2] = out
                known = (_seg(out, sizes[i + 2], relu=True),)
                i += 2
            else:
                i += 1
        return z

    def _layer_input(self, i: int, z: dict[int, str], x0: Operand, sizes) -> Operand:
        return x0 if i == 0 else (_seg(z[i], sizes[i], relu=True),)

    # Backward: the output error is known all at once, so layer n-1 is distributive over
    # W^T, its streamed errors feed a collective PE for layer n-2, and so on.
    def backward(
        self,
        net: str,
        wnet: str,
        sizes: tuple[int, ...],
        z: dict[int, str],
        x0: Operand,
        delta: Operand,
        grads: bool,
        input_cols: tuple[int, int] | None,
    ) -> str | None:
        """Returns the buffer of the input error (columns ``input_cols``), if asked for."""
        n = len(sizes) - 1
        i = n - 1
        while i >= 0:
            if i == 0 and not grads and input_cols is None:
                return None
            name = f"{net}_bwd{i}"
            col0, ncols = (0, sizes[0]) if i > 0 or input_cols is None else input_cols
            length = sizes[i] if i > 0 else ncols
            p = Pass(name, net, length)
            need_eps = i > 0 or input_cols is not None
            if need_eps:
                p.source = Dot(WeightTap(param_key(wnet, "w", i), "col", col0), delta, None)
            if i > 0:
                p.mask_buffer = z[i]
            if grads:
                xs = self._layer_input(i, z, x0, sizes)
                p.outer_ks.append(OuterKnownStream(grad_key(wnet, "w", i), delta, xs))
                self.grad(grad_key(wnet, "w", i), sizes[i + 1], sizes[i], 0, True,
                          self.spec.batch, name)
            self.passes.append(p)
            if i == 0:
                if not need_eps:
                    return None
                p.store = self.buffer(f"{net}.eps0", length, name)
                return p.store
            # the collective half: layer i-1 consumes the streamed delta_i
            if grads:
                x_prev = self._layer_input(i - 1, z, x0, sizes)
                p.outer_sk.append(OuterStreamKnown(grad_key(wnet, "w", i - 1), x_prev))
                p.bias.append(BiasStream(grad_key(wnet, "b", i - 1)))
                self.grad(grad_key(wnet, "w", i - 1), sizes[i], sizes[i - 1], 0, False,
                          self.spec.batch, name)
                self.grad(grad_key(wnet, "b", i - 1), sizes[i], 1, 0, False, self.spec.batch, name)
            if i - 1 == 0 and input_cols is None:
                return None
            c0, m = (0, sizes[i - 1]) if i - 1 > 0 else input_cols
            eps = self.buffer(f"{net}.eps{i - 1}", m, name)
            p.collective = Collective(WeightTap(param_key(wnet, "w", i - 1), "row", c0), m, eps,
                                      None, relu_in=False)
            if i - 1 == 0:
                return eps
            dname = self.buffer(f"{net}.delta{i - 1}", sizes[i - 1], name)
            bias_grad = grad_key(wnet, "b", i - 2) if grads else None
            p.post.append(PostOp("relu_mask", (eps, z[i - 1]), dname, sizes[i - 1], bias_grad))
            if bias_grad:  # updated all at once by the post operation: one row
                self.grad(bias_grad, 1, sizes[i - 1], 1, False, self.spec.batch, name)
            delta = (_seg(dname, sizes[i - 1]),)
            i -= 2
        return None


def _fuse_through(b: _Builder) -> None:
    """Merge the through-critic's last forward pass into its first backward pass.

    With an even number of critic layers the last forward pass streams the
    pre-activations that mask the first backward pass, over the same dimension; the
    backward source does not depend on it (the output error is a constant), so one pass
    forms both dot products and masks in the same cycle.
    """
    fwd = [p for p in b.passes if p.net == "through" and "_fwd" in p.name]
    bwd = [p for p in b.passes if p.net == "through" and "_bwd" in p.name]
    if not fwd or not bwd:
        return
    last, first = fwd[-1], bwd[0]
    if last.collective is not None or last.store != first.mask_buffer:
        return
    first.mask_dot = last.source
    first.mask_buffer = None
    b.passes.remove(last)
    del b.buffers[last.store]


def _assign_k(spec: DesignSpec, passes: list[Pass]) -> None:
    names = {p.name for p in passes}
    for name, _ in spec.hardware.k_pass:
        if name not in names:
            raise ConfigError(
                f"'hardware.k_pass.{name}': no such pass in this design; passes: "
                f"{', '.join(sorted(names))}"
            )
    explicit = dict(spec.hardware.k_pass)
    for p in passes:
        if p.name in explicit:
            if explicit[p.name] > p.length:
                raise ConfigError(
                    f"'hardware.k_pass.{p.name}' = {explicit[p.name]} exceeds the pass's "
                    f"stream length {p.length}; allowed: 1 to {p.length}"
                )
            p.k = explicit[p.name]
        else:
            p.k = min(spec.hardware.k, p.length)  # the global K is capped per pass


def buffers_read(p: Pass) -> set[str]:
    """The names of every buffer a pass reads: its dot operands, mask, outer-product
    operands and post-operation inputs."""
    reads: set[str] = set()
    for dot in (p.source, p.mask_dot):
        if dot:
            reads |= {s.buffer for s in dot.x}
    if p.mask_buffer:
        reads.add(p.mask_buffer)
    for o in p.outer_sk:
        reads |= {s.buffer for s in o.x}
    for o in p.outer_ks:
        reads |= {s.buffer for s in o.d} | {s.buffer for s in o.x}
    for post in p.post:
        reads |= set(post.ins)
    return {r for r in reads if r}


def _deps(b: _Builder) -> None:
    owner = {name: buf.owner for name, buf in b.buffers.items()}
    for p in b.passes:
        p.deps = tuple(sorted({owner[r] for r in buffers_read(p)
                               if owner[r] not in ("batch", p.name)}))


def build_plan(spec: DesignSpec) -> Plan:
    """The PE chain of ``spec``: both DDPG passes of the kernel semantics.

    A spec with ``k = "auto"`` must be elaborated first (:func:`generator.hw.design.elaborate`
    writes the chosen K into it).
    """
    if spec.hardware.k_auto and not spec.hardware.k_pass:
        raise ValueError(f"design {spec.name!r} asks for k = \"auto\": elaborate it first "
                         "(generator.hw.design.elaborate)")
    if spec.batch < 2:
        raise ConfigError(
            f"'network.batch' = {spec.batch}: the hardware needs batch >= 2, so that the "
            "critic error (2/B)(q - y) fits the W-bit datapath"
        )
    n = spec.numeric
    S, A, B = spec.state_size, spec.action_size, spec.batch
    b = _Builder(spec)
    for name, length in (("s", S), ("a", A), ("y", 1)):
        b.buffer(name, length, "batch")
    s_op = (_seg("s", S),)

    # Critic pass: Q(s, a), error e = (2/B)(q - y), back to the critic's weights.
    csizes = spec.critic_sizes
    cx0 = (_seg("s", S), _seg("a", A))
    cz = b.forward("critic", "critic", csizes, cx0, skip_last=False)
    cn = len(csizes) - 1
    q_buf = cz[cn]
    fwd_last = next(p for p in reversed(b.passes) if p.net == "critic")
    e_buf = b.buffer("critic.e", 1, fwd_last.name)
    two_over_b = quantize_scalar(2.0 / B, n)
    fwd_last.post.append(PostOp("critic_error", (q_buf, "y"), e_buf, 1,
                                grad_key("critic", "b", cn - 1), two_over_b))
    b.grad(grad_key("critic", "b", cn - 1), 1, 1, 1, False, B, fwd_last.name)  # one row of 1
    b.grad("q", B, 1, 1, False, 1, fwd_last.name)
    b.backward("critic", "critic", csizes, cz, cx0, (_seg(e_buf, 1),), True, None)

    # Actor pass: mu(s), then through the critic at (s, mu) back to the action, then
    # back through the actor with delta_mu = eps_a * tanh'(mu).
    asizes = spec.actor_sizes
    an = len(asizes) - 1
    az = b.forward("actor", "actor", asizes, s_op, skip_last=False)
    a_last = next(p for p in reversed(b.passes) if p.net == "actor")
    mu = b.buffer("actor.mu", A, a_last.name)
    a_last.post.append(PostOp("tanh", (az[an],), mu, A))
    tx0 = (_seg("s", S), _seg(mu, A))
    tz = b.forward("through", "critic", csizes, tx0, skip_last=True)
    dq = (Segment("", 0, 1, const=-quantize_scalar(1.0 / B, n)),)
    eps_a = b.backward("through", "critic", csizes, tz, tx0, dq, False, (S, A))
    assert eps_a is not None
    t_last = b.passes[-1]
    dmu = b.buffer("actor.delta_mu", A, t_last.name)
    t_last.post.append(PostOp("tanh_grad", (eps_a, mu), dmu, A, grad_key("actor", "b", an - 1)))
    b.grad(grad_key("actor", "b", an - 1), 1, A, 1, False, B, t_last.name)  # one row of A
    b.backward("actor", "actor", asizes, az, s_op, (_seg(dmu, A),), True, None)

    _fuse_through(b)
    _assign_k(spec, b.passes)
    _deps(b)
    for p in b.passes:
        if p.collective:
            p.collective_stored = any(p.collective.out in buffers_read(q)
                                      for q in b.passes if q is not p)
    # Group sizes of the gradient stores follow the passes that update them.
    by_name = {p.name: p for p in b.passes}
    stores = []
    for key in [f"grad.{k}" for k in param_shapes(spec)] + ["q"]:
        g = b.grads[key]
        k = g.k or by_name[g.owner].k
        stores.append(GradStore(g.key, g.rows, g.cols, k, g.by_col, g.terms, g.owner))
    return Plan(spec, b.passes, b.buffers, stores)
