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

# Registers from a PE's operand inputs to its registered products (fx_mul + product reg).
MUL_LATENCY = 1


@dataclass(frozen=True)
class PostTiming:
    """One post operation: its inputs are read at ``reads`` (one stage per input, in
    ``PostOp.ins`` order); its result is valid at ``result`` (written to its buffer and its
    bias gradient there, so stored at ``result + 1``)."""

    reads: tuple[int, ...]
    result: int


@dataclass(frozen=True)
class PassTiming:
    """Stage numbers of one pass (see the module docstring)."""

    issue: int  # operands and weight rows selected for the multipliers
    stream: int  # the K streamed values: stored, masked, consumed
    outer: int  # outer-product terms valid: the gradient stores take them
    collective: int  # collective outputs valid (the last group's sums)
    collective_write: int  # ... written to their buffer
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
    stream = 2  # products registered (1), sums and saturation registered (2)
    outer = stream + MUL_LATENCY
    collective = stream + MUL_LATENCY  # partial sums of the registered products, combinational
    collective_write = collective
    core = stream + 1
    if p.collective:
        core = max(core, collective_write + 1)
    if p.outer_sk or p.outer_ks:
        core = max(core, outer + 1)
    posts = tuple(PostTiming(tuple(core for _ in po.ins), core) for po in p.post)
    latency = max([core] + [po.result + 1 for po in posts])
    return PassTiming(0, stream, outer, collective, collective_write, core, posts, latency)
