"""Verilog emitter: a :class:`~generator.hw.design.Design` -> ``rtl/`` files, file list,
manifest.

Fixed parameterised modules (multiplier, PEs, stores, sequencer) are rendered with
just their header; the templates produce what varies with the config: one module
per pass of the chain, the tanh table and the top level. Output depends only on
the spec, so the same config always gives byte-identical files.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import jinja2

from generator import __version__
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text
from generator.contract.layout import GRAD, param_shapes, parse_key
from generator.hw import postops
from generator.hw.cycles import cycle_report
from generator.hw.design import Design, module_name
from generator.hw.manifest import MANIFEST, manifest
from generator.hw.pipeline import MUL_LATENCY, POST_MUL_LATENCY
from generator.hw.plan import Dot, Operand, Pass, Plan, WeightTap, buffers_read
from generator.hw.postops import post_kind
from generator.hw.stream import (
    STATUS_WORDS,
    Status,
    chain_starts_early,
    param_offsets,
    stream_layout,
)

from .templating import template_environment

TEMPLATES = "verilog"  # templates/verilog/, packaged as generator.templates

# Parameterised modules, in dependency order: (file stem, purpose).
_FIXED = [
    ("fx_mul18", "registered 18 x 18 multiplier (an ECP5 MULT18X18D with PECHAIN_ECP5_DSP)"),
    ("fx_mul", "fixed-point multiplier"),
    ("fx_sat", "saturation to the W-bit range"),
    ("add_tree", "pipelined adder tree of 3-input adds"),
    ("pe_distributive", "distributive processing element"),
    ("pe_collective", "collective processing element"),
    ("pe_outer", "outer-product processing element of the weight gradients"),
    ("grad_store", "gradient accumulators (memories of rows, or register FIFOs), read by beat"),
    ("load_buffer", "input buffer of the parameters and the minibatch"),
    ("weight_bank", "weight rows in a memory of group words, from the stream, read by group"),
    ("sample_buffer", "streamed values kept for a later pass, in block RAM"),
    ("pass_sequencer", "sample and group sequencer of one pass"),
    ("axis_register", "AXI4-Stream register slice (skid buffer)"),
]


def _port(name: str, prefix: str) -> str:
    return prefix + name.replace(".", "_")


def _clog2(n: int) -> int:
    return max(1, math.ceil(math.log2(n))) if n > 1 else 1


def _hex(value: int, width: int) -> str:
    return f"{width}'sh{value & ((1 << width) - 1):0{(width + 3) // 4}x}"


def _acc_width(terms: int, term_width: int) -> int:
    """Bits holding a sum of ``terms`` values of ``term_width`` bits exactly."""
    return term_width + max(0, math.ceil(math.log2(terms)))


class _PassView:
    """Template context of one pass: the plan's pass with ports and widths resolved."""

    def __init__(self, plan: Plan, p: Pass, rams: dict[str, dict[str, Any]],
                 offsets: dict[str, int]):
        self.plan = plan
        self.p = p
        n = plan.spec.numeric
        self.w = n.width
        self.pw = 2 * n.width - n.frac_bits
        self.name = p.name
        self.module = f"pass_{p.name}"
        self.length, self.k, self.groups = p.length, p.k, p.groups
        self.timing = t = p.timing
        self.latency, self.core = t.latency, t.core
        self.pad_words = p.groups * p.k - p.length  # zero words completing the last group
        self.sample_width = _clog2(plan.spec.batch + 1)
        self.group_width = _clog2(p.groups)
        self.q_group_width = _clog2(plan.spec.batch)
        # the tags of every stage (each pass reads the ones its PEs need)
        self.stages = list(range(t.stages))
        self.deps = list(p.deps)
        self.weights: dict[str, dict[str, Any]] = {}
        self.reads: dict[str, dict[str, Any]] = {}
        self.owns: dict[str, dict[str, Any]] = {}
        self.operands: list[dict[str, Any]] = []
        self.rows: dict[tuple[str, int], dict[str, Any]] = {}
        self.grads: list[dict[str, Any]] = []
        self.banks: list[dict[str, Any]] = []
        self.rams = rams  # ram_buffers(plan)
        self.offsets = offsets  # param_offsets(plan)
        self.ram_reads: list[dict[str, Any]] = []
        self.ram_write: dict[str, Any] | None = None
        self.description: list[str] = []
        self._build()

    # --- resolving names ---------------------------------------------------------------

    def _weight(self, key: str) -> str:
        port = _port(key, "w_")
        words = math.prod(param_shapes(self.plan.spec)[key])
        self.weights.setdefault(port, {"port": port, "words": words, "partial": None})
        return port

    def _buffer(self, name: str) -> str:
        port = _port(name, "buf_")
        entry = {"port": port, "length": self.plan.buffers[name].length,
                 "stride": buffer_stride(self.plan, name)}
        if self.plan.buffers[name].owner == self.p.name:
            self.owns[port] = entry
        else:
            self.reads[port] = entry
        return port

    def _row(self, name: str, stage: int, words: int) -> str:
        """The wire holding the first ``words`` words of the sample at ``stage`` in buffer
        ``name``."""
        port = self._buffer(name)
        row = self.rows.setdefault((port, stage), {
            "wire": f"{port}_at{stage}", "port": port, "stride": buffer_stride(self.plan, name),
            "stage": stage, "words": 0})
        row["words"] = max(row["words"], words)
        return row["wire"]

    def _operand(self, op: Operand, stage: int, tag: str) -> str:
        wire = f"{tag}_s{stage}"
        segs, offset = [], 0
        parts = []
        for seg in op:
            if seg.buffer == "":
                segs.append({"const": _hex(seg.const, self.w), "offset": offset,
                             "length": seg.length, "relu": False})
                parts.append(f"constant {seg.const / self.plan.spec.numeric.one:g}")
            else:
                row = self._row(seg.buffer, stage, seg.start + seg.length)
                segs.append({"const": None, "row": row, "start": seg.start,
                             "length": seg.length, "relu": seg.relu, "offset": offset})
                rng = "" if seg.start == 0 and seg.length == self.plan.buffers[seg.buffer].length \
                    else f"[{seg.start}:{seg.start + seg.length}]"
                parts.append(f"{'ReLU(' if seg.relu else ''}{seg.buffer}{rng}"
                             f"{')' if seg.relu else ''}")
            offset += seg.length
        what = ", ".join(parts)
        self.operands.append({"wire": wire, "length": offset, "stage": stage,
                              "segments": segs, "what": what, "comment": f"{tag}: {what}"})
        return wire

    def _ram_read(self, name: str, stage: int, flags: bool = False) -> str:
        """The K words of (sample, group) at ``stage`` of a block-RAM buffer, named
        RAM_AHEAD cycles ahead: the wire holding them, or with ``flags`` the wire holding
        their K z > 0 flags (a buffer read as a ReLU mask keeps them)."""
        port = _port(name, "buf_")
        if all(r["port"] != port for r in self.ram_reads):  # one read port per buffer
            self.ram_reads.append({"port": port, "stage": stage, "ahead": stage - RAM_AHEAD,
                                   "wire": f"{port}_rdata",
                                   "flags": bool(self.rams[name]["flags"])})
        return f"{port}_rpos" if flags else f"{port}_rdata"

    def _tap(self, tap: WeightTap, inner: int, stage: int) -> dict[str, Any]:
        rows, cols = param_shapes(self.plan.spec)[tap.matrix]
        if tap.by == "row" and self.plan.spec.hardware.stream_words <= self.p.k * cols:
            # rows read K at a time: a bank, one memory of group words (weight_bank.sv),
            # read one cycle ahead of the stage, when a beat brings each lane at most one word
            name = f"bank{len(self.banks)}"
            ahead = "issue_next_group" if stage == 0 else f"s{stage - 1}_group"
            ahead_en = "issue_next_moves" if stage == 0 else f"s{stage - 1}_valid"
            bank = {"name": name, "matrix": tap.matrix, "rows": rows, "cols": cols,
                    "col0": tap.col0, "ncols": inner, "stage": stage, "ahead": ahead,
                    "ahead_en": ahead_en,
                    "offset": self.offsets[tap.matrix]}
            self.banks.append(bank)
            return {"by": "bank", "bank": bank, "matrix": tap.matrix, "col0": tap.col0,
                    "cols": cols}
        port = self._weight(tap.matrix)
        if tap.by == "col" and (tap.col0 > 0 or tap.col0 + self.p.length < cols):
            last = tap.col0 + self.p.length - 1
            self.weights[port]["partial"] = f"only columns {tap.col0} .. {last} are read"
        pad_rows = self.p.groups * self.p.k
        return {"port": port, "by": tap.by, "col0": tap.col0, "rows": rows, "cols": cols,
                "matrix": tap.matrix, "pad_rows": pad_rows,
                "padded": _zero_pad(port, (pad_rows - rows) * cols)}

    def _dot(self, dot: Dot, tag: str) -> dict[str, Any]:
        x = self._operand(dot.x, self.timing.issue, f"{tag}_x")
        what = "rows" if dot.tap.by == "row" else "columns"
        return {
            "n": dot.n, "x": x, "tap": self._tap(dot.tap, dot.n, self.timing.issue),
            "bias": self._weight(dot.bias) if dot.bias else None,
            "bias_padded": _zero_pad(_port(dot.bias, "w_"), self.pad_words) if dot.bias else None,
            "acc_width": _acc_width(dot.n + 1, self.pw),
            "comment": f"{'sat(b + ' if dot.bias else 'sat('}{what} of {dot.tap.matrix} . "
                       f"{self.operands[-1]['what']})",
        }

    def _grad(self, key: str, lanes: int, term_width: int) -> str:
        store = next(s for s in self.plan.stores if s.key == key)
        prefix = _port(key.removeprefix(GRAD), "g_")
        span = store.cols if store.by_col else store.rows
        self.grads.append({"prefix": prefix, "lanes": lanes, "term_width": term_width,
                           "group_width": _clog2(math.ceil(span / store.k))})
        return prefix

    # --- the pass ------------------------------------------------------------------------

    def _build(self) -> None:
        p, k = self.p, self.p.k
        self.summary = _summary(p)
        self.source = self._dot(p.source, "source") if p.source else None
        self.mask_dot = self._dot(p.mask_dot, "mask") if p.mask_dot else None
        t = self.timing
        self.mask_buffer = self.mask_ram = None
        if p.mask_buffer in self.rams:
            self.mask_ram = self._ram_read(p.mask_buffer, t.stream, flags=True)
        elif p.mask_buffer:
            self.mask_buffer = self._row(p.mask_buffer, t.stream, p.length)
        self.store = None
        if p.store in self.rams:
            self.ram_write = {"port": _port(p.store, "buf_"), "stage": t.stream}
        elif p.store:
            self.store = self._buffer(p.store)
        self.stride = p.groups * p.k
        self.collective = None
        if p.collective:
            c = p.collective
            self.collective = {
                "m": c.m, "tap": self._tap(c.tap, c.m, t.stream), "stored": p.collective_stored,
                "out": self._buffer(c.out) if p.collective_stored else None,
                "bias": self._weight(c.bias) if c.bias else None, "relu_in": c.relu_in,
                "acc_width": _acc_width(p.length + 1, self.pw),
                "comment": f"{c.out} = sat({'b + ' if c.bias else ''}sum over the stream of "
                           f"{c.tap.matrix} x {'ReLU(stream)' if c.relu_in else 'stream'})",
            }
        self.outer_sk = []
        for o in p.outer_sk:
            x = self._operand(o.x, t.stream, _port(o.grad.removeprefix(GRAD), "x_"))
            prefix = self._grad(o.grad, k * _op_len(o.x), self.pw)
            self.outer_sk.append({"prefix": prefix, "x": x, "cols": _op_len(o.x),
                                  "comment": f"{o.grad}[l, :] += stream_l x "
                                             f"{self.operands[-1]['what']}"})
        self.outer_ks = []
        for o in p.outer_ks:
            d = self._operand(o.d, t.stream, _port(o.grad.removeprefix(GRAD), "d_"))
            dc = self.operands[-1]["what"]
            x_ram = None
            if len(o.x) == 1 and o.x[0].buffer in self.rams:
                seg = o.x[0]
                x_ram = {"wire": self._ram_read(seg.buffer, t.stream), "relu": seg.relu}
                x, xc = None, f"ReLU({seg.buffer})" if seg.relu else seg.buffer
            else:
                x = self._operand(o.x, t.stream, _port(o.grad.removeprefix(GRAD), "xs_"))
                xc = self.operands[-1]["what"]
            prefix = self._grad(o.grad, _op_len(o.d) * k, self.pw)
            self.outer_ks.append({"prefix": prefix, "d": d, "x": x, "x_ram": x_ram,
                                  "rows": _op_len(o.d),
                                  "comment": f"{o.grad}[:, l] += {dc} x {xc}[l]"})
        self.bias = []
        # a store's update is announced from the stage STORE_AHEAD before its own
        # (upd_ahead_*): every store's update stage (the outer products, the stream, a post
        # result, q's read) is that far past issue
        updates = ([("an outer product", t.outer)] if p.outer_sk or p.outer_ks else []) + (
            [("a bias gradient", t.stream)] if p.bias else [])
        for po, pt in zip(p.post, t.posts, strict=True):
            if po.bias_grad:
                updates.append((f"{po.kind}'s result", pt.result))
            if post_kind(po.kind).stores_q:
                updates.append((f"{po.kind}'s q", pt.reads[0]))
        for what, stage in updates:
            if stage < STORE_AHEAD:
                raise RuntimeError(f"{p.name}: {what} updates a gradient store at stage "
                                   f"{stage}, which cannot be announced {STORE_AHEAD} "
                                   "stages ahead")
        for o in p.bias:
            prefix = self._grad(o.grad, k, self.w)
            self.bias.append({"prefix": prefix, "comment": f"{o.grad}[l] += stream_l"})
        self.post = []
        for po, pt in zip(p.post, t.posts, strict=True):
            kind = post_kind(po.kind)
            # the pass's own collective outputs are read as they leave the PE; tanh reads
            # them unsaturated (its range test is the saturation's too): (name, row, width)
            ins = [((local, "collect_acc", str(self.collective["acc_width"]))
                    if po.kind == "tanh" else (local, "collect_y", "WIDTH"))
                   if p.collective and buf == p.collective.out
                   else (local, self._row(buf, stage, po.length), "WIDTH")
                   for local, buf, stage in zip(kind.inputs, po.ins, pt.reads, strict=True)]
            bias = self._grad(po.bias_grad, po.length, self.w) if po.bias_grad else None
            if kind.stores_q:
                self._grad("q", 1, self.w)
            text = postops.comment(kind, po.out, po.ins)
            if po.bias_grad:
                text += f"; {po.bias_grad} += {po.out}"
            self.post.append({
                "kind": po.kind, "name": po.kind, "ins": ins, "out": self._buffer(po.out),
                "length": po.length, "bias_grad": bias, "comment": text,
                "const": _hex(po.const, self.w), "stores_q": kind.stores_q,
                "reads": pt.reads, "result": pt.result,
                "en": {name: f"s{stage}_post" for name, stage in pt.steps.items()},
                "ce": {name: _ce(stage, regs) for name, (stage, regs) in pt.ce.items()},
            })
        if p.deps:
            self.description.append(f"Starts a sample once {', '.join(p.deps)} finished it.")
        mults = p.multiplier_groups()
        self.description.append(
            f"Multipliers: {p.multipliers} ("
            + ", ".join(f"{name} {count}" for name, count in mults.items()) + ")."
        )
        # ports in a stable order: weights, reads, owned buffers, gradients
        self.weights_list = list(self.weights.values())
        self.reads_list = [v for key, v in self.reads.items() if key not in self.owns]
        readers = {seg for other in plan_reads(self.plan) for seg in other}
        for entry in self.owns.values():
            entry["exported"] = entry["port"] in readers
        self.owns_list = list(self.owns.values())
        self.uses_p_width = any(post_kind(po.kind).wide_product for po in p.post)

    def ports(self) -> list[dict[str, Any]]:
        """The module's ports in a stable order: control, weights, reads, owned, gradients."""
        sw, b = self.sample_width, self.plan.spec.batch
        decls = [("input  wire                        clk", None),
                 ("input  wire                        rst", None),
                 ("input  wire                        run", None),
                 ("input  wire                        dep_ok", None)]
        if self.deps:
            decls.append((f"output wire [{sw - 1}:0]                 sample", None))
        decls.append((f"output wire [{sw - 1}:0]                 done_count", None))
        if self.banks:
            decls += [("input  wire                        prm_wr_en", None),
                      ("input  wire                        prm_wr_rewind", None),
                      ("input  wire [WORDS*32-1:0]       prm_wr_data", None)]
        kw, gw = self.k * self.w, self.group_width
        if self.ram_write:
            port = self.ram_write["port"]
            decls += [(f"output wire                        {port}_we", None),
                      (f"output wire [{sw - 1}:0]                 {port}_wsample", None),
                      (f"output wire [{gw - 1}:0]                 {port}_wgroup", None),
                      (f"output wire [{kw - 1}:0]               {port}_wdata", None)]
        for r in self.ram_reads:
            decls += [(f"output wire [{sw - 1}:0]                 {r['port']}_rsample", None),
                      (f"output wire [{gw - 1}:0]                 {r['port']}_rgroup", None),
                      (f"input  wire [{kw - 1}:0]               {r['port']}_rdata", None)]
            if r["flags"]:
                decls.append((f"input  wire [{self.k - 1}:0]                 {r['port']}_rpos",
                              None))
        for w in self.weights_list:
            waive = f"{w['port']}: {w['partial']}" if w["partial"] else None
            decls.append((f"input  wire [{w['words']}*WIDTH-1:0] {w['port']}", waive))
        for r in self.reads_list:
            decls.append((f"input  wire [{b}*{r['stride']}*WIDTH-1:0] {r['port']}", None))
        for o in self.owns_list:
            if o["exported"]:
                decls.append((f"output reg  [{b}*{o['stride']}*WIDTH-1:0] {o['port']}", None))
        for g in self.grads:
            decls += [(f"output wire                        {g['prefix']}_valid", None),
                      (f"output wire                        {g['prefix']}_load", None),
                      (f"output wire [{g['group_width'] - 1}:0]                 "
                       f"{g['prefix']}_group", None),
                      (f"output wire [{g['lanes']}*{g['term_width']}-1:0] {g['prefix']}_terms",
                       None),
                      (f"output wire                        {g['prefix']}_ahead_valid", None),
                      (f"output wire                        {g['prefix']}_ahead_load", None),
                      (f"output wire [{g['group_width'] - 1}:0]                 "
                       f"{g['prefix']}_ahead_group", None)]
        return [{"decl": d, "waive": w} for d, w in decls]

    def context(self) -> dict[str, Any]:
        return {
            "name": self.name, "module": self.module, "summary": self.summary,
            "description": self.description, "length": self.length, "k": self.k,
            "groups": self.groups, "latency": self.latency, "core": self.core,
            "t": self.timing, "mul_latency": MUL_LATENCY, "store_ahead": STORE_AHEAD,
            "post_mul_latency": POST_MUL_LATENCY,
            "sample_width": self.sample_width, "group_width": self.group_width,
            "q_group_width": self.q_group_width, "stages": self.stages, "deps": self.deps,
            "weights": self.weights_list, "reads": self.reads_list, "owns": self.owns_list,
            "grads": self.grads, "banks": self.banks, "operands": self.operands,
            "source": self.source,
            "mask_dot": self.mask_dot, "mask_buffer": self.mask_buffer,
            "mask_ram": self.mask_ram, "store": self.store, "ram_write": self.ram_write,
            "ram_reads": self.ram_reads,
            "stride": self.stride, "pad_words": self.pad_words, "ports": self.ports(),
            "rows": list(self.rows.values()),
            "collective": self.collective, "outer_sk": self.outer_sk, "outer_ks": self.outer_ks,
            "bias": self.bias, "post": self.post, "uses_p_width": self.uses_p_width,
        }


def _ce(first: int, registers: int) -> str:
    """The clock enables of a multiplier whose inputs are taken at stage ``first``: the
    post flags of its ``registers`` stages, the last one first."""
    return "{" + ", ".join(f"s{first + j}_post" for j in reversed(range(registers))) + "}"


STORE_AHEAD = 2  # a gradient store's update is announced this many stages before it
RAM_AHEAD = 2  # a sample buffer's read latency: the read register and the output register


def store_lanes(rows: int, cols: int, k: int, by_col: bool) -> int:
    """A gradient store's update terms a group: K columns of every row, or K whole rows
    (``grad_store``'s LANES)."""
    return rows * k if by_col else k * cols


def ram_form(rows: int, cols: int, k: int, by_col: bool, words: int) -> bool:
    """Whether ``grad_store`` takes its RAM form for these parameters: its ``USE_RAM``
    (templates/verilog/grad_store.sv.j2), which this mirrors."""
    lanes = store_lanes(rows, cols, k, by_col)
    span = cols if by_col else rows
    ahead = 5 if k * cols > 16 else 2
    return not by_col and span > k and (ahead + 2) * words <= lanes + 1


def store_parts(rows: int, cols: int, k: int, by_col: bool, words: int) -> list[dict[str, int]]:
    """The ``grad_store`` instances a gradient store is built of, in result order.

    A store updated by column groups (K columns of every row) whose rows, each a
    COLS x 1 store of groups of K consecutive elements, take the RAM form is built as ROWS
    such stores: row r's K terms are lanes r*K .. r*K+K-1 of the group's update (the
    FIFO form's lane order) and its elements are the store's result words r*COLS ..
    r*COLS+COLS-1. The FIFO form would move every element on every update (the paper
    design's dW1a: 540 words), the RAM form reads and writes the group's row only. Any
    other store is one instance. Each part: ``rows``, ``cols``, ``by_col`` (its
    parameters), ``offset`` (its first element's word in the store), ``lane0`` and
    ``lanes`` (its slice of the update's terms)."""
    if by_col and ram_form(cols, 1, k, False, words):
        return [{"rows": cols, "cols": 1, "by_col": 0, "offset": r * cols, "lane0": r * k,
                 "lanes": k, "suffix": f"_r{r}" if rows > 1 else ""} for r in range(rows)]
    return [{"rows": rows, "cols": cols, "by_col": int(by_col), "offset": 0, "lane0": 0,
             "lanes": store_lanes(rows, cols, k, by_col), "suffix": ""}]


def ram_buffers(plan: Plan) -> dict[str, dict[str, Any]]:
    """The buffers kept in block RAM (sample_buffer.sv): a pass's streamed values that one
    other pass, grouped alike (same K and length), reads only a group at a time at a stage
    RAM_AHEAD or more past its issue stage: as its ReLU mask and as the stream-indexed input of an
    outer product. Name -> {"owner", "reader", "stage", "flags"} (flags: the reader's mask,
    so the buffer keeps each word's z > 0 flag); the other buffers are registers."""
    out: dict[str, dict[str, Any]] = {}
    for owner in plan.passes:
        name = owner.store
        if name is None:
            continue
        readers = [q for q in plan.passes if name in buffers_read(q)]
        if len(readers) != 1 or readers[0] is owner:
            continue
        r = readers[0]
        t = r.timing
        if r.k != owner.k or r.length != owner.length or t.stream < RAM_AHEAD \
                or t.mask != t.stream:
            continue
        whole = [o for o in r.outer_ks
                 if len(o.x) == 1 and o.x[0].buffer == name and o.x[0].start == 0
                 and o.x[0].length == plan.buffers[name].length]
        other = [seg for dot in (r.source, r.mask_dot) if dot for seg in dot.x
                 if seg.buffer == name]
        other += [seg for o in r.outer_sk for seg in o.x if seg.buffer == name]
        other += [seg for o in r.outer_ks for seg in o.d if seg.buffer == name]
        other += [seg for o in r.outer_ks if o not in whole for seg in o.x
                  if seg.buffer == name]
        if other or any(name in post.ins for post in r.post):
            continue
        if r.mask_buffer != name and not whole:
            continue
        out[name] = {"owner": owner.name, "reader": r.name, "stage": t.stream,
                     "flags": r.mask_buffer == name}
    return out


def buffer_stride(plan: Plan, name: str) -> int:
    """Words per sample of a buffer: streamed values are kept in whole groups."""
    buf = plan.buffers[name]
    owner = next((p for p in plan.passes if p.name == buf.owner), None)
    if owner is not None and owner.store == name:
        return owner.groups * owner.k
    return buf.length


def _zero_pad(port: str, words: int) -> str:
    """``port`` extended with ``words`` zero words above it."""
    return f"{{{{({words}*WIDTH){{1'b0}}}}, {port}}}" if words else port


def plan_reads(plan: Plan) -> list[set[str]]:
    """Per pass, the ports of the buffers it reads that another pass owns."""
    return [{_port(n, "buf_") for n in buffers_read(p)
             if plan.buffers[n].owner not in (p.name, "batch")} for p in plan.passes]


def _op_len(op: Operand) -> int:
    return sum(s.length for s in op)


def _summary(p: Pass) -> str:
    kind = {"critic": "critic pass", "actor": "actor pass", "through": "actor pass, "
            "through the critic"}[p.net]
    direction = "forward" if "_fwd" in p.name else "backward"
    return f"Pass {p.name} ({kind}, {direction})"


def _environment() -> jinja2.Environment:
    env = template_environment(TEMPLATES)
    env.globals["zero_pad"] = _zero_pad
    return env


def render(design: Design) -> dict[str, str]:
    """All RTL files of the design: file name -> text."""
    plan = design.plan
    spec, n = plan.spec, plan.spec.numeric
    env = _environment()
    env.globals["mp"] = spec.hardware.module_prefix  # before every module name (macros too)
    common = {
        "version": __version__, "config_name": spec.name, "config_hash": spec.config_hash(),
        "width": n.width, "frac": n.frac_bits, "nearest": int(n.rounding == "nearest"),
        "batch": spec.batch,
    }
    files: dict[str, str] = {}

    def emit(module: str, template: str, purpose: str, **ctx: Any) -> None:
        name = f"{module}.sv"  # one module per file, named after it
        files[name] = env.get_template(template).render(
            file_name=name, purpose=purpose, template=template, **common, **ctx
        )

    for stem, purpose in _FIXED:
        emit(module_name(spec, stem), f"{stem}.sv.j2", purpose)

    table = [int(v) for v in nx.tanh_table(n)]
    emit(module_name(spec, "tanh_pwl"), "tanh_pwl.sv.j2", "piecewise-linear tanh", table=table,
         segments=n.tanh_segments, shift=n.tanh_index_shift,
         index_bits=max(1, int(math.log2(n.tanh_segments))),
         range_raw=int(n.tanh_range * n.one), range_str=f"{n.tanh_range:g}",
         lit=lambda v: _hex(v, n.width), lit1=lambda v: _hex(v, n.width + 1),
         post_mul_latency=POST_MUL_LATENCY)

    rams, offsets = ram_buffers(plan), param_offsets(plan)
    beat_bits = stream_layout(plan).beat_bits
    views = [_PassView(plan, p, rams, offsets) for p in plan.passes]
    for v in views:
        emit(module_name(spec, v.module), "pass.sv.j2", f"{v.summary} of the PE chain",
             p=v.context(), words=spec.hardware.stream_words, beat_width=beat_bits)

    emit(design.top, "top.sv.j2", "top level: AXI4-Stream job interface and the PE chain",
         top=design.top, **_top_context(plan, views, rams, offsets))
    return files


def _top_context(plan: Plan, views: list[_PassView], rams: dict[str, dict[str, Any]],
                 offsets: dict[str, int]) -> dict[str, Any]:
    spec, n = plan.spec, plan.spec.numeric
    rep = cycle_report(plan)
    lay = rep.layout
    words = lay.words_per_beat
    # The tensors some pass reads whole (biases, matrices read by columns) are held in load
    # buffers, one per run of consecutive such tensors; the others live in weight banks.
    read = {w["port"] for v in views for w in v.weights_list}
    weights: list[dict[str, Any]] = []
    param_buffers: list[dict[str, Any]] = []
    for key, shape in param_shapes(spec).items():
        if _port(key, "w_") not in read:
            continue
        first, size = offsets[key], math.prod(shape)
        run = param_buffers[-1] if param_buffers else None
        if run is None or run["end"] != first:
            run = {"name": f"params{len(param_buffers)}", "begin": first, "end": first,
                   "tensors": []}
            param_buffers.append(run)
        run["end"] = first + size
        run["tensors"].append(key)
        weights.append({"port": _port(key, "w_"), "buffer": run["name"], "words": size,
                        "first": first, "comment": f"{key} {'x'.join(map(str, shape))}"})
    for run in param_buffers:
        run["first_beat"] = run["begin"] // words
        run["beats"] = -(-run["end"] // words) - run["first_beat"]
    for w in weights:
        run = next(r for r in param_buffers if r["name"] == w["buffer"])
        w["offset"] = w["first"] - run["first_beat"] * words
    batch_buffers, offset = [], 0
    for name in ("s", "a", "y"):
        length = plan.buffers[name].length
        batch_buffers.append({"port": _port(name, "buf_"), "offset": offset, "length": length})
        offset += spec.batch * length
    exported = {port for reads in plan_reads(plan) for port in reads} \
        - {_port(name, "buf_") for name in rams}
    buffers = [{"port": _port(b.name, "buf_"), "length": b.length,
                "stride": buffer_stride(plan, b.name)}
               for b in plan.buffers.values() if _port(b.name, "buf_") in exported]
    pw = 2 * n.width - n.frac_bits
    stores = []
    for st in plan.stores:
        prefix = _port(st.key.removeprefix(GRAD), "g_")
        key = parse_key(st.key)
        outer = key is not None and key.is_weight
        term_width = pw if outer else n.width
        span = st.cols if st.by_col else st.rows
        lanes = store_lanes(st.rows, st.cols, st.k, st.by_col)
        stores.append({
            "key": st.key, "prefix": prefix, "rows": st.rows, "cols": st.cols, "k": st.k,
            "by_col": int(st.by_col), "term_width": term_width, "lanes": lanes,
            "acc_width": _acc_width(st.terms, term_width),
            "group_width": _clog2(math.ceil(span / st.k)),
            "parts": store_parts(st.rows, st.cols, st.k, st.by_col, words),
        })
    status_words = ["{28'd0, status}", "compute_cycles"]
    status_beats = [[(j, status_words[b * words + j]) for j in range(words)
                     if b * words + j < STATUS_WORDS] for b in range(lay.status_beats)]
    return {
        "actor_sizes": " -> ".join(map(str, spec.actor_sizes)),
        "critic_sizes": " -> ".join(map(str, spec.critic_sizes)),
        "numeric": n.describe(), "words": words, "layout": lay,
        "param_words": plan.param_words, "batch_words": plan.batch_words,
        "result_words": plan.result_words, "beat_width": lay.beat_bits,
        "rams": [_ram_context(plan, name, info) for name, info in rams.items()],
        "weights": weights, "param_buffers": param_buffers, "batch_buffers": batch_buffers,
        "buffers": buffers,
        "passes": [v.context() for v in views], "stores": stores,
        "status_beats": status_beats, "status_codes": _status_localparams(),
        "early_start": chain_starts_early(plan),
    }


def _ram_context(plan: Plan, name: str, info: dict[str, Any]) -> dict[str, Any]:
    owner = next(p for p in plan.passes if p.name == info["owner"])
    return {"port": _port(name, "buf_"), "name": name, "owner": info["owner"],
            "reader": info["reader"], "groups": owner.groups, "lanes": owner.k,
            "flags": info["flags"],
            "sample_width": _clog2(plan.spec.batch + 1), "group_width": _clog2(owner.groups)}


def _status_localparams(indent: int = 21, width: int = 100) -> str:
    """``ST_OK = 4'd0, ...`` from the stream protocol's status table, wrapped at ``width``
    columns after the ``indent`` columns of ``    localparam [3:0] ``."""
    items = [f"ST_{s.name} = 4'd{s.value}" for s in Status]
    lines, line = [], ""
    for i, item in enumerate(items):
        piece = item + ("," if i < len(items) - 1 else ";")
        if line and indent + len(line) + 1 + len(piece) > width:
            lines.append(line)
            line = piece
        else:
            line = f"{line} {piece}" if line else piece
    lines.append(line)
    return ("\n" + " " * indent).join(lines)


def write_design(design: Design, out: str | Path) -> list[Path]:
    """Write ``out/rtl/*.sv``, ``out/rtl/files.f`` and ``out/manifest.json``, every file
    atomically (a reader never sees half a file; a failure leaves the old file)."""
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"output path exists and is not a directory: {out_dir}")
    files = render(design)
    rtl = out_dir / "rtl"
    try:
        rtl.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"cannot write the design to {out_dir}: {err}") from None
    written = [atomic_write_text(rtl / name, text) for name, text in files.items()]
    order = list(files)  # dependency order: leaf modules first, the top last
    atomic_write_text(rtl / "files.f", "".join(f"{name}\n" for name in order))
    doc = manifest(design, [f"rtl/{name}" for name in order])
    atomic_write_text(out_dir / MANIFEST, json.dumps(doc, indent=2, sort_keys=True) + "\n")
    return written
