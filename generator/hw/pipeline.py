"""Pipeline timing of the PE chain: every stage number and latency, in one place.

A pass's sequencer tags each issued group with its sample and group number and moves the
tags down one stage a cycle (stage 0 issues). Every PE and post operation of the pass
works at fixed stages of that pipeline; :func:`pass_timing` gives them. The plan's
``Pass.core_latency`` and ``Pass.latency``, the cycle model, the Verilog emitter (which
hands the stage numbers to the templates) and the MaxJ emitter all read them from here.

Stage numbers mean: a value *read* at stage s is taken from the tags of stage s; a value
*valid* at stage s can be read by logic of stage s (it was registered at the end of
stage s - 1, or is combinational from such registers).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

# fx_mul: registered inputs, the M register (the product), the registered output (rounded,
# plus an addend: the DSP's C input). The operand multiplexers sit in the stage before it.
MUL_LATENCY = 3
# The m_axis register slice (axis_register): each output beat leaves one cycle after the
# kernel forms it, so a job's last beat is one cycle later.
OUTPUT_LATENCY = 1
# Adder trees are balanced trees of registered 3-input adds: one carry chain a level.
ADD_ARITY = 3


def tree_levels(terms: int, outs: int = 1) -> int:
    """Registered levels of 3-input adds that reduce ``terms`` values to at most ``outs``."""
    levels = 0
    while terms > outs:
        terms = -(-terms // ADD_ARITY)
        levels += 1
    return levels


def dot_levels(n: int) -> int:
    """Adder-tree levels of a distributive PE's dot product of ``n`` terms (the bias enters
    the output stage of the first multiplier, so it is no term of the tree)."""
    return tree_levels(n)


def collective_levels(k: int) -> int:
    """Levels that reduce a collective PE's K products of a group to two, which the
    accumulator adds to its partial sum in one 3-input add."""
    return tree_levels(k, 2)


@dataclass(frozen=True)
class PostKindTiming:
    """How a post-operation kind reads its inputs and when its result is valid, relative
    to the stage ``t0`` at which it reads its first input: input i is read ``leads[i]``
    stages before ``t0``; the result is valid ``latency`` stages after ``t0``; ``steps``
    names its registers and multipliers: (name, offset of the stage that loads the first
    register from ``t0``, registers in a row)."""

    leads: tuple[int, ...]
    latency: int
    steps: tuple[tuple[str, int, int], ...] = ()


# The last multiplier of a post operation has no output register of its own: its rounded
# product is registered where the result is kept (the result's buffer, written per sample,
# and the bias-gradient store), so it has the input and M registers only.
POST_MUL_LATENCY = MUL_LATENCY - 1

# critic_error (q, y): q - y registered, saturated into the multiplier by 2/B.
# tanh (z): tanh_pwl -- the table read into the multiplier's input registers, the product
#   plus the segment's base as it is stored.
# tanh_grad (eps, mu): sat(1 - mul(mu, mu)) from an earlier stage (mu is known when the
#   sample starts), so only the multiplication by eps follows the collective's sums.
# relu_mask (eps, z): a multiplexer in front of the result's registers.
POST_TIMING: dict[str, PostKindTiming] = {
    "critic_error": PostKindTiming((0, 0), 1 + POST_MUL_LATENCY,
                                   (("diff", 0, 1), ("scale", 1, POST_MUL_LATENCY))),
    "tanh": PostKindTiming((0,), POST_MUL_LATENCY, (("tanh", 0, POST_MUL_LATENCY),)),
    "tanh_grad": PostKindTiming((0, MUL_LATENCY + 1), POST_MUL_LATENCY,
                                (("square", -(MUL_LATENCY + 1), MUL_LATENCY), ("slope", -1, 1),
                                 ("scale", 0, POST_MUL_LATENCY))),
    "relu_mask": PostKindTiming((0, 0), 0, ()),
}


@dataclass(frozen=True)
class PostTiming:
    """One post operation: its inputs are read at ``reads`` (one stage per input, in
    ``PostOp.ins`` order); its result is valid at ``result`` (written to its buffer and its
    bias gradient there, so stored at ``result + 1``); ``steps`` the stages of its
    internal registers by name."""

    reads: tuple[int, ...]
    result: int
    steps: dict[str, int]  # the stage of each register or multiplier by name
    ce: dict[str, tuple[int, int]]  # (stage, registers in a row) by name


@dataclass(frozen=True)
class PassTiming:
    """Stage numbers of one pass (see the module docstring)."""

    issue: int  # operands and weight rows selected into the multipliers' input registers
    bias: int  # the distributive PEs' bias selected (it enters the multipliers' output stage)
    source_levels: int  # adder-tree levels of the source PE (made as deep as needed)
    mask_levels: int  # ... of the mask PE
    stream: int  # the K streamed values (saturated sums): stored, masked, consumed
    mask: int  # the mask (z > 0 of the mask PE or buffer) is applied: at the stream, or
    # (mask_late) to the collective PE's products of the stream, MUL_LATENCY stages on
    mask_late: bool
    outer: int  # outer-product terms valid: the gradient stores take them
    collective_levels: int  # adder-tree levels of the collective PE's products
    collective: int  # collective outputs valid (the last group's saturated sums)
    collective_write: int  # ... registered, written to their buffer (when it is stored)
    core: int  # cycles from the last group's issue until every PE result is stored
    posts: tuple[PostTiming, ...]
    latency: int  # cycles from the last group's issue until the sample is done

    @property
    def stages(self) -> int:
        """Tag stages the sequencer provides: 0 .. latency - 1."""
        return self.latency


def pass_timing(p: Any) -> PassTiming:
    """The stages of a :class:`~generator.hw.plan.Pass`'s PEs and post operations (the plan
    imports this module, so the pass is not typed here)."""
    issue = 0
    src = dot_levels(p.source.n) if p.source else 0
    msk = dot_levels(p.mask_dot.n) if p.mask_dot else 0
    # A fused forward dot that masks a stream only a collective PE consumes masks that PE's
    # products instead (mul(w, 0) = 0): the stream need not wait for the mask.
    late = (p.mask_dot is not None and p.collective is not None and p.store is None
            and not (p.outer_sk or p.outer_ks or p.bias))
    if late:
        stream = issue + max(MUL_LATENCY + src, msk)
        source_levels, mask_levels = stream - issue - MUL_LATENCY, stream - issue
        mask = stream + MUL_LATENCY
    elif p.source:  # else the stream only indexes an outer product's operand, read at issue
        source_levels = mask_levels = max(src, msk)
        stream = mask = issue + MUL_LATENCY + source_levels
    else:
        source_levels = mask_levels = 0
        stream = mask = issue
    outer = stream + MUL_LATENCY
    clevels = collective_levels(p.k)
    collective = stream + MUL_LATENCY + clevels + 1  # products, tree, accumulator
    collective_write = collective + 1
    core = stream + 1
    if p.collective:
        core = max(core, collective_write + 1 if p.collective_stored else collective)
    if p.outer_sk or p.outer_ks:
        core = max(core, outer + 1)
    own = {p.store: stream + 1}
    if p.collective:
        own[p.collective.out] = collective
    posts = []
    for po in p.post:
        kt = POST_TIMING[po.kind]
        t0 = max(own.get(buf, 0) + lead for buf, lead in zip(po.ins, kt.leads, strict=True))
        reads = tuple(t0 - lead for lead in kt.leads)
        # the collective's outputs are taken as they leave the PE, at that stage only
        assert all(r == collective for buf, r in zip(po.ins, reads, strict=True)
                   if p.collective and buf == p.collective.out), (p.name, po.kind)
        posts.append(PostTiming(reads, t0 + kt.latency,
                                {name: t0 + off for name, off, _ in kt.steps},
                                {name: (t0 + off, regs) for name, off, regs in kt.steps}))
    latency = max([core] + [po.result + 1 for po in posts])
    return PassTiming(issue, issue + MUL_LATENCY - 1, source_levels, mask_levels, stream, mask,
                      late, outer, clevels, collective, collective_write, core, tuple(posts),
                      latency)
