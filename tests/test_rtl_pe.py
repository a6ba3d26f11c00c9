"""Unit cosimulation of each PE template over parameter sweeps, against the numeric contract.

Icarus Verilog runs these (it builds a small module in a fraction of a second);
each parameter set is one build, fed per-cycle random vectors that include the
extremes of the raw range, and every output is compared with the golden functions.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import require_iverilog

from cosim.sim import MODELS, build_sources, play
from generator.contract import numerics as nx
from generator.contract.kernel import FixedArith
from generator.contract.spec import NumericSpec, load_spec
from generator.emit.verilog import render
from generator.hw.design import elaborate
from generator.hw.pipeline import (
    MUL_LATENCY,
    POST_MUL_LATENCY,
    collective_levels,
    dot_levels,
    tree_levels,
)

pytestmark = [pytest.mark.hardware, pytest.mark.rtl]

ROOT = Path("build/pe")
FORMATS = {
    "q4_12": NumericSpec(4, 12, "floor", 2.0, 16),
    "q4_12n": NumericSpec(4, 12, "nearest", 2.0, 16),
    "q8_24": NumericSpec(8, 24, "floor", 4.0, 256),
    "q8_24n": NumericSpec(8, 24, "nearest", 4.0, 256),
    "q6_10": NumericSpec(6, 10, "floor", 4.0, 64),
    # tanh tables at the edges: R as large as the format holds (every z in the table's
    # range), and two segments (a one-bit index)
    "q3_13": NumericSpec(3, 13, "floor", 4.0, 64),
    "q4_12s2": NumericSpec(4, 12, "floor", 1.0, 2),
}


@cache
def _sources(fmt: str) -> tuple[Path, ...]:
    """The PE files rendered for one number format (the tanh table depends on it)."""
    spec = dataclasses.replace(load_spec("configs/tiny.toml"), numeric=FORMATS[fmt])
    files = render(elaborate(spec))
    out = ROOT / fmt / "rtl"
    out.mkdir(parents=True, exist_ok=True)
    names = ["fx_mul18.sv", "fx_mul.sv", "fx_sat.sv", "add_tree.sv", "pe_distributive.sv",
             "pe_collective.sv", "pe_outer.sv", "grad_store.sv", "tanh_pwl.sv",
             "axis_register.sv", "weight_bank.sv", "sample_buffer.sv"]
    for name in names:
        (out / name).write_text(files[name])
    return tuple(out / name for name in names)


# The simulation model of the ECP5 multiplier block fx_mul18 instantiates with PECHAIN_ECP5_DSP.
MULT18X18D = MODELS["PECHAIN_ECP5_DSP"]


def _run(fmt: str, top: str, params: dict[str, int], request: dict,
         ecp5_dsp: bool = False) -> list[dict[str, int]]:
    require_iverilog()
    tag = "_".join(f"{k}{v}" for k, v in sorted(params.items())) + ("_ecp5" if ecp5_dsp else "")
    sources = [*([MULT18X18D] if ecp5_dsp else []), *_sources(fmt)]
    b = build_sources(sources, top, ROOT / fmt / f"{top}_{tag}", "icarus",
                      parameters=params, defines=("PECHAIN_ECP5_DSP",) if ecp5_dsp else ())
    return play(b, request, test_module="cosim.tb_pe")["samples"]


def _pack(values, width: int) -> int:
    mask = (1 << width) - 1
    return sum((int(v) & mask) << (i * width) for i, v in enumerate(values))


def _unpack(word: int, count: int, width: int) -> np.ndarray:
    mask, sign = (1 << width) - 1, 1 << (width - 1)
    vals = [(word >> (i * width)) & mask for i in range(count)]
    return np.array([v - (1 << width) if v & sign else v for v in vals], dtype=np.int64)


def _raw(n: NumericSpec, rng: np.random.Generator, shape) -> np.ndarray:
    """Raw values over the whole range, one in four pinned to an extreme."""
    v = rng.integers(n.raw_min, n.raw_max, size=shape, endpoint=True, dtype=np.int64)
    ext = rng.choice(np.array([n.raw_min, n.raw_max, 0, 1, -1]), size=shape)
    return np.where(rng.random(shape) < 0.25, ext, v)


def _small(n: NumericSpec, rng: np.random.Generator, shape) -> np.ndarray:
    """Values within +-2: realistic operands whose sums rarely saturate."""
    return np.clip(rng.integers(-2 * n.one, 2 * n.one, size=shape), n.raw_min, n.raw_max)


def _operands(n, rng, shape, t):
    return _raw(n, rng, shape) if t % 2 else _small(n, rng, shape)


@pytest.mark.parametrize(
    ("fmt", "n_in", "k", "extra"),
    [("q4_12", 1, 1, 0), ("q4_12", 1, 2, 2), ("q4_12", 5, 1, 0), ("q4_12n", 5, 5, 1),
     ("q8_24", 7, 3, 0), ("q8_24n", 29, 6, 0), ("q6_10", 4, 2, 0), ("q8_24", 28, 2, 0)],
)
def test_pe_distributive(fmt, n_in, k, extra):
    """``extra`` adder-tree levels beyond what N needs (a pass aligns two dots so)."""
    n = FORMATS[fmt]
    w_, pw = n.width, 2 * n.width - n.frac_bits
    levels = dot_levels(n_in) + extra
    depth = MUL_LATENCY + levels
    rng = np.random.default_rng(n_in * 10 + k)
    steps = 24
    xs = [_operands(n, rng, n_in, t) for t in range(steps)]
    ws = [_operands(n, rng, (k, n_in), t) for t in range(steps)]
    bs = [_operands(n, rng, k, t) for t in range(steps)]
    cycles, issued = [], []  # issued: the cycle index of each step's operands
    for x, w in zip(xs, ws, strict=True):
        while rng.random() < 0.3:  # bubbles (en low, other operands): the PE holds z
            cycles.append({"en": 0, "x": _pack(_raw(n, rng, n_in), w_),
                           "w": _pack(_raw(n, rng, k * n_in), w_)})
        issued.append(len(cycles))
        cycles.append({"en": 1, "x": _pack(x, w_), "w": _pack(w.reshape(-1), w_)})
    cycles += [{"en": 0, "x": 0, "w": 0} for _ in range(MUL_LATENCY)]
    # the bias follows its step by MUL_LATENCY - 1 cycles; other cycles see garbage
    for c in cycles:
        c["bias"] = _pack(_raw(n, rng, k), w_)
    for t, i in enumerate(issued):
        cycles[i + MUL_LATENCY - 1]["bias"] = _pack(bs[t], w_)
    params = {"N": n_in, "K": k, "WIDTH": w_, "FRAC": n.frac_bits,
              "NEAREST": int(n.rounding == "nearest"),
              "ACC_WIDTH": pw + math.ceil(math.log2(n_in + 1)), "MUL_LATENCY": MUL_LATENCY,
              "LEVELS": levels, "POS": int(levels > 0)}
    samples = _run(fmt, "pe_distributive", params,
                   {"cycles": cycles, "outputs": ["z", "pos", "neg"], "drain": depth + 2})
    arith = FixedArith(n)
    for t, i in enumerate(issued):
        want = arith.dense(xs[t][None, :], ws[t], bs[t])[0]
        np.testing.assert_array_equal(_unpack(samples[i + depth]["z"], k, w_), want, err_msg=t)
        want_pos = (want > 0) if levels > 0 else np.zeros(k, dtype=bool)
        np.testing.assert_array_equal(_unpack(samples[i + depth]["pos"], k, 1) != 0, want_pos,
                                      err_msg=t)
        np.testing.assert_array_equal(_unpack(samples[i + depth]["neg"], k, 1) != 0, want < 0,
                                      err_msg=t)
        if i + 1 < len(cycles) and cycles[i + 1]["en"] == 0:  # held through a bubble
            np.testing.assert_array_equal(_unpack(samples[i + depth + 1]["z"], k, w_), want,
                                          err_msg=t)


@pytest.mark.parametrize(
    ("terms", "outs", "extra"),
    [(1, 1, 1), (2, 1, 0), (3, 1, 0), (4, 1, 0), (7, 1, 1), (9, 1, 0), (10, 1, 0), (28, 1, 0),
     (2, 2, 1), (5, 2, 0), (6, 2, 0), (7, 2, 0), (19, 2, 1)],
)
def test_add_tree(terms, outs, extra):
    """Exact sums of full-range terms at LEVELS cycles, held through bubbles; with one sum,
    its z > 0 flag (POS) beside it, on sums that are zero, one and minus one too."""
    width, levels = 13, tree_levels(terms, outs) + extra
    sum_width = width + math.ceil(math.log2(terms)) if terms > 1 else width
    rng = np.random.default_rng(terms * 10 + outs)
    vals = [rng.integers(-(1 << (width - 1)), 1 << (width - 1), size=terms) for _ in range(30)]
    for i, target in zip(range(2, 30, 4), [0, 1, -1, 0, 1, -1, 0], strict=False):
        # the last term makes the sum target, where that is in range (else the sum is small)
        last = target - int(vals[i][:-1].sum())
        vals[i][-1] = min(max(last, -(1 << (width - 1))), (1 << (width - 1)) - 1)
    valid = [int(rng.random() < 0.7) for _ in range(30)] + [0] * (levels + 1)
    cycles = []
    for c in range(len(valid)):
        ce = sum(valid[c - d] << d for d in range(levels) if c - d >= 0)
        terms_now = vals[c] if c < len(vals) else np.zeros(terms, dtype=np.int64)
        cycles.append({"ce": ce, "terms": _pack(terms_now, width)})
    params = {"TERMS": terms, "WIDTH": width, "SUM_WIDTH": sum_width, "OUTS": outs,
              "LEVELS": levels, "POS": int(outs == 1)}
    samples = _run("q4_12", "add_tree", params,
                   {"cycles": cycles, "outputs": ["sums", "pos"], "drain": levels + 2})
    sums = [int(v.sum()) for v in vals]
    if outs == 1:  # the flag takes every value, and a zero sum is no positive one
        assert {s > 0 for s in sums} == {True, False} and 0 in sums
    last = None
    for c in range(len(cycles)):
        if c < len(vals) and valid[c]:
            last = vals[c]
        if last is None or c + levels >= len(samples):
            continue
        got = _unpack(samples[c + levels]["sums"], outs, sum_width)
        assert got.sum() == last.sum(), c
        assert samples[c + levels]["pos"] == int(outs == 1 and last.sum() > 0), c


@pytest.mark.parametrize(
    ("fmt", "m", "k", "length"),
    [("q4_12", 1, 1, 4), ("q4_12n", 5, 3, 7), ("q8_24", 3, 4, 4), ("q8_24n", 5, 6, 108),
     ("q6_10", 2, 2, 5)],
)
def test_pe_collective(fmt, m, k, length):
    n = FORMATS[fmt]
    w_ = n.width
    rng = np.random.default_rng(m * 100 + k * 10 + length)
    groups = math.ceil(length / k)
    cycles, expect = [], []  # expect: (cycle index of the last group, y)
    biases = []  # (cycle index of the first group, bias)
    keeps = []  # (cycle index of a group, its lanes' mask)
    for sample in range(4):
        u = _operands(n, rng, groups * k, sample)
        u[length:] = 0  # past the stream's end
        w = _operands(n, rng, (groups * k, m), sample)
        bias = _operands(n, rng, m, sample)
        keep = (rng.random(groups * k) < 0.7).astype(np.int64)  # a mask on the products
        for g in range(groups):
            while rng.random() < 0.3:  # bubbles: the PE must hold its partial sums
                cycles.append({"in_valid": 0, "in_first": 0, "in_last": 0, "u": 0, "w": 0,
                               "bias": _pack(bias, w_)})
            lanes = slice(g * k, g * k + k)
            if g == 0:
                first_at = len(cycles)
            keeps.append((len(cycles), keep[lanes]))
            cycles.append({"in_valid": 1, "in_first": int(g == 0),
                           "in_last": int(g == groups - 1), "u": _pack(u[lanes], w_),
                           "w": _pack(w[lanes].reshape(-1), w_), "bias": _pack(bias, w_)})
        want = nx.sat(bias + (keep[:, None] * nx.mul(w, u[:, None], n)).sum(axis=0), n)
        expect.append((len(cycles) - 1, want))
        biases.append((first_at, bias))
    levels = collective_levels(k)
    depth = MUL_LATENCY + levels + 1
    cycles.append({"in_valid": 0, "in_first": 0, "in_last": 0, "u": 0, "w": 0, "bias": 0})
    # The bias is read when a sample's first group reaches the accumulator (stage depth - 1):
    # a pass holds it for the whole job; here it changes between samples.
    cycles += [dict(cycles[-1]) for _ in range(depth)]
    for c, cyc in enumerate(cycles):
        now = [b for first, b in biases if first + depth - 1 <= c]
        cyc["bias"] = _pack(now[-1] if now else biases[0][1], w_)
        cyc["keep"] = int(rng.integers(0, 1 << k))  # what the mask is at other cycles
    for c, lanes in keeps:  # ... and with a group's products, MUL_LATENCY cycles on
        cycles[c + MUL_LATENCY]["keep"] = _pack(lanes, 1)
    params = {"M": m, "K": k, "WIDTH": w_, "FRAC": n.frac_bits,
              "NEAREST": int(n.rounding == "nearest"),
              "ACC_WIDTH": 2 * w_ - n.frac_bits + math.ceil(math.log2(length + 1)),
              "MUL_LATENCY": MUL_LATENCY, "LEVELS": levels}
    samples = _run(fmt, "pe_collective", params,
                   {"cycles": cycles, "outputs": ["y", "y_valid", "y_q", "y_q_valid"],
                    "drain": depth + 3})
    valid_at = [i - depth for i, s in enumerate(samples) if s["y_valid"] == 1]
    assert valid_at == [i for i, _ in expect]
    valid_q_at = [i - depth - 1 for i, s in enumerate(samples) if s["y_q_valid"] == 1]
    assert valid_q_at == [i for i, _ in expect]
    for i, want in expect:
        np.testing.assert_array_equal(_unpack(samples[i + depth]["y"], m, w_), want)
        np.testing.assert_array_equal(_unpack(samples[i + depth + 1]["y_q"], m, w_), want)


@pytest.mark.parametrize(
    ("rows", "cols", "k", "by_col", "words", "offset"),
    [(5, 3, 2, 0, 1, 0), (4, 7, 3, 1, 2, 3), (2, 2, 2, 0, 8, 5), (1, 5, 1, 0, 3, 7),
     (5, 1, 2, 0, 1, 2), (5, 12, 5, 1, 4, 0), (3, 2, 4, 0, 1, 0),
     # more than a read-out block (64 words, or 32 beats of 3): the store shifts
     (9, 8, 4, 0, 1, 70), (10, 11, 3, 1, 3, 2), (13, 7, 4, 0, 16, 5),
     # beats that start inside a group and wrap round the lanes: the RAM form, but for
     # (7, 4, 2, 0, 4, 6) and (8, 3, 3, 0, 4, 9), whose beats are over a quarter of a group
     (7, 4, 2, 0, 4, 6), (6, 5, 2, 0, 2, 1), (8, 3, 3, 0, 4, 9), (4, 4, 2, 0, 2, 3),
     (6, 4, 2, 0, 2, 5), (5, 1, 3, 0, 1, 2), (7, 6, 2, 0, 3, 6), (8, 5, 3, 0, 4, 9),
     # ... past 16 lanes: the lanes read through group and bank registers (a partial last
     # bank; beats of a seventh of a group, at the form's limit for 20, 27 and 34 lanes)
     (6, 10, 2, 0, 1, 4), (6, 10, 2, 0, 3, 4), (4, 9, 3, 0, 4, 7), (5, 12, 3, 0, 5, 3),
     (6, 17, 2, 0, 5, 2), (4, 19, 1, 0, 2, 2), (5, 40, 2, 0, 3, 5),
     # ... one word a beat: the chain read-out (a partial last group, a
     # store that starts beat 0, three groups, a far offset)
     (6, 10, 2, 0, 1, 0), (7, 9, 2, 0, 1, 3), (5, 17, 1, 0, 1, 1), (9, 20, 3, 0, 1, 2),
     (3, 24, 1, 0, 1, 0), (4, 40, 1, 0, 1, 150),
     # ... and up to 16 lanes (the chain's shortest row is 5 lanes; 4 and 3 keep the
     # look-ahead)
     (12, 1, 4, 0, 1, 5), (13, 1, 6, 0, 1, 3), (7, 2, 2, 0, 1, 1), (9, 5, 1, 0, 1, 0),
     (108, 1, 6, 0, 1, 2592),
     # beats wider than a quarter of a group (a seventh past 16 lanes): the FIFO form
     (7, 3, 2, 0, 4, 6), (8, 2, 3, 0, 5, 9), (4, 3, 2, 0, 2, 0), (5, 12, 3, 0, 8, 3),
     (4, 9, 3, 0, 5, 7), (5, 12, 3, 0, 6, 3)],
)
def test_grad_store(rows, cols, k, by_col, words, offset):
    """Three jobs: the first one's read-out is cut short after half its beats (as by a
    reset), the second is read in full, each beat held for 0-2 cycles before rd_next
    (often back to back), then a third read in full with every beat taken back to back (as
    the top does); a reset comes between the first two, an update announced just before it.
    Groups arrive in order with random gaps, each announced two cycles before
    (upd_ahead_*), and some gaps announce an update that does not come (as a reset
    cancels one); the read-out starts on the third cycle after the last
    update (as the top's status beat guarantees), with rd_rewind high until then; rd_out
    holds the store's words and zeros elsewhere. Row groups of more than one group and a
    beat at most a quarter of a group (a seventh past 16 lanes) use the RAM form, the others
    the FIFO form."""
    n = FORMATS["q4_12"]
    w_, tw = n.width, 2 * n.width - n.frac_bits
    batch = 3
    acc_w = tw + math.ceil(math.log2(batch))
    span = cols if by_col else rows
    groups = math.ceil(span / k)
    lanes = rows * k if by_col else k * cols
    rng = np.random.default_rng(rows * 1000 + cols * 10 + k)
    beats = math.ceil((offset + rows * cols) / words) + 1
    idle = {"rst": 0, "upd_valid": 0, "upd_load": 0, "upd_group": 0, "upd_terms": 0,
            "upd_ahead_valid": 0, "upd_ahead_load": 0, "upd_ahead_group": 0,
            "rd_next": 0, "rd_rewind": 1}
    cycles: list[dict[str, int]] = [idle | {"rst": 1}] * 2   # the reset after power-up
    checks: list[tuple[int, list[int]]] = []   # (cycle, expected rd_out words)

    def job(read_beats: int, back_to_back: bool = False) -> None:
        acc = np.zeros((rows, cols), dtype=np.int64)
        for sample in range(batch):
            for g in range(groups):
                # full-range terms, most shifted down so that sums also stay in range
                # (a saturated result hides which value was summed)
                terms = (rng.integers(-(1 << (tw - 1)), 1 << (tw - 1), size=lanes)
                         >> rng.integers(0, 9, size=lanes))
                for lane in range(lanes):
                    r, c = ((lane // k, g * k + lane % k) if by_col
                            else (g * k + lane // cols, lane % cols))
                    if r < rows and c < cols:
                        acc[r, c] = (0 if sample == 0 else acc[r, c]) + terms[lane]
                    else:
                        terms[lane] = 0  # the padding lanes of a partial group
                cycles.append(idle | {"upd_valid": 1, "upd_load": int(sample == 0),
                                      "upd_group": g, "upd_terms": _pack(terms, tw)})
                if sample < batch - 1 or g < groups - 1:
                    # a gap, in which an update may be announced and cancelled
                    for _ in range(int(rng.integers(0, 3))):
                        cycles.append(idle | ({"upd_ahead_valid": 1,
                                               "upd_ahead_load": int(rng.integers(0, 2)),
                                               "upd_ahead_group": int(rng.integers(0, groups))}
                                              if rng.random() < 0.3 else {}))
        # an update that does not come is announced only for a cycle up to the last
        # update's: not in the cycle before the last update
        cycles[-2] = cycles[-2] | {"upd_ahead_valid": 0, "upd_ahead_load": 0,
                                   "upd_ahead_group": 0}
        # Read the beats in order from 0, the store's elements being result words
        # offset.., the other words zero.
        results = list(nx.sat(acc, n).reshape(-1))
        cycles.extend([idle] * 2)
        for b in range(read_beats):
            want = [results[b * words + j - offset]
                    if 0 <= b * words + j - offset < rows * cols else 0
                    for j in range(words)]
            beat = idle | {"rd_rewind": 0}
            # held for 0-2 cycles (beat 0 for 1-2): often taken in the cycle after the
            # beat before; with back_to_back always, as the top takes them from a ready sink
            hold = (0 if b else 1) if back_to_back else int(rng.integers(0 if b else 1, 3))
            for _ in range(hold):
                checks.append((len(cycles), want))
                cycles.append(beat)
            checks.append((len(cycles) - 1, want))   # rd_out in the cycle that takes it
            cycles.append(beat | {"rd_next": 1})

    job(beats // 2)
    # an update announced, then a reset that cancels it
    cycles.append(idle | {"upd_ahead_valid": 1, "upd_ahead_load": 0,
                          "upd_ahead_group": int(rng.integers(0, groups))})
    cycles.append(idle | {"rst": 1})
    cycles.append(idle)
    job(beats)
    job(beats, back_to_back=True)
    # every update announced two cycles before (a cycle may also announce one that does
    # not come, above)
    for i in range(2, len(cycles)):
        if cycles[i]["upd_valid"]:
            cycles[i - 2] = cycles[i - 2] | {
                "upd_ahead_valid": 1, "upd_ahead_load": cycles[i]["upd_load"],
                "upd_ahead_group": cycles[i]["upd_group"]}
    params = {"ROWS": rows, "COLS": cols, "K": k, "BY_COL": by_col, "WIDTH": w_,
              "TERM_WIDTH": tw, "ACC_WIDTH": acc_w, "WORDS": words, "OFFSET": offset,
              "GROUP_WIDTH": max(1, math.ceil(math.log2(groups))),
              "BEAT_WIDTH": max(1, math.ceil(math.log2(beats)))}
    samples = _run("q4_12", "grad_store", params, {"cycles": cycles, "outputs": ["rd_out"]})
    for i, want in checks:
        # a sample shows the outputs after the cycle's inputs and clock edge
        got = _unpack(samples[i + 1]["rd_out"], words, w_)
        np.testing.assert_array_equal(got, want, err_msg=f"cycle {i}")


@pytest.mark.parametrize(
    ("rows", "cols", "k", "col0", "ncols", "words", "offset"),
    [(5, 3, 2, 0, 3, 1, 0), (4, 5, 3, 3, 2, 1, 7), (7, 4, 3, 0, 4, 4, 6), (6, 5, 2, 1, 3, 8, 13),
     (9, 2, 4, 0, 2, 8, 3), (3, 6, 3, 0, 6, 16, 1), (8, 3, 8, 0, 3, 2, 5), (10, 7, 1, 2, 5, 4, 2),
     (7, 2, 4, 0, 2, 8, 4), (5, 4, 3, 1, 2, 12, 9)],
)
def test_weight_bank(rows, cols, k, col0, ncols, words, offset):
    """Two parameter sections with random gaps between beats (the second only after a
    rewind, as the next job's), each followed by reads of random groups: every group reads
    its K rows' columns col0 .. col0+ncols-1 the cycle after rd_group names it with rd_en,
    the words hold while rd_en is low, and the rows past the matrix's end read zero. The
    matrix sits at word ``offset`` of a section whose other words are random too."""
    n = FORMATS["q4_12"]
    w_ = n.width
    groups = math.ceil(rows / k)
    section = offset + rows * cols + int(words * 1.5)
    beats = math.ceil(section / words)
    rng = np.random.default_rng(rows * 100 + cols * 10 + k + offset)
    idle = {"rst": 0, "wr_en": 0, "wr_rewind": 1, "wr_data": 0, "rd_en": 0, "rd_group": 0}
    cycles: list[dict[str, int]] = [idle | {"rst": 1}] * 2   # the reset after power-up
    checks: list[tuple[int, np.ndarray]] = []

    def load_and_read() -> None:
        values = _raw(n, rng, beats * words)
        matrix = values[offset:offset + rows * cols].reshape(rows, cols)
        cycles.extend([idle] * 2)
        for b in range(beats):
            for _ in range(int(rng.integers(0, 2))):
                cycles.append(idle | {"wr_rewind": 0})   # tvalid low between beats
            cycles.append(idle | {"wr_en": 1, "wr_rewind": 0,
                                  "wr_data": _pack(values[b * words:(b + 1) * words], 32)})
        cycles.extend([idle] * 2)
        padded = np.zeros((groups * k, cols), dtype=np.int64)
        padded[:rows] = matrix
        for g in [int(x) for x in rng.integers(0, groups, size=2 * groups)] + [groups - 1]:
            want = padded[g * k:(g + 1) * k, col0:col0 + ncols].reshape(-1)
            checks.append((len(cycles), want))
            cycles.append(idle | {"rd_en": 1, "rd_group": g})
            # without rd_en the words of the group read last stay, whatever rd_group says
            for _ in range(int(rng.integers(0, 3))):
                checks.append((len(cycles), want))
                cycles.append(idle | {"rd_group": int(rng.integers(0, groups))})

    load_and_read()
    load_and_read()
    params = {"ROWS": rows, "COLS": cols, "K": k, "COL0": col0, "NCOLS": ncols, "WIDTH": w_,
              "WORDS": words, "OFFSET": offset,
              "GROUP_WIDTH": max(1, math.ceil(math.log2(groups))),
              "BEAT_WIDTH": max(1, math.ceil(math.log2(beats)))}
    samples = _run("q4_12", "weight_bank", params, {"cycles": cycles, "outputs": ["rd_w"]})
    for i, want in checks:
        got = _unpack(samples[i + 1]["rd_w"], k * ncols, w_)
        np.testing.assert_array_equal(got, want, err_msg=f"cycle {i}")


@pytest.mark.parametrize(("batch", "groups", "lanes", "flags"),
                         [(8, 18, 6, 1), (3, 5, 2, 0), (3, 5, 2, 1), (1, 4, 3, 1), (5, 1, 1, 0)])
def test_sample_buffer(batch, groups, lanes, flags):
    """A producer writes every (sample, group) of a job in order, a consumer then reads them
    back in a random order, each two cycles after naming it, and a second job overwrites
    the first. With FLAGS each word's z > 0 flag comes with it (zero, negative, positive
    and extreme words are all written); without, the flags read 0."""
    n = FORMATS["q4_12"]
    w_ = n.width
    sw = max(1, math.ceil(math.log2(batch + 1)))
    gw = max(1, math.ceil(math.log2(groups)))
    rng = np.random.default_rng(batch * 100 + groups * 10 + lanes)
    idle = {"wr_en": 0, "wr_sample": 0, "wr_group": 0, "wr_data": 0, "rd_sample": 0,
            "rd_group": 0}
    cycles: list[dict[str, int]] = []
    checks: list[tuple[int, np.ndarray]] = []
    for _job in range(2):
        data = _raw(n, rng, (batch, groups, lanes))
        data.flat[rng.choice(data.size, max(1, data.size // 8), replace=False)] = 0
        order = [(b, g) for b in range(batch) for g in range(groups)]
        for b, g in order:
            cycles.append(idle | {"wr_en": 1, "wr_sample": b, "wr_group": g,
                                  "wr_data": _pack(data[b, g], w_)})
        for i in rng.permutation(len(order)):
            b, g = order[i]
            checks.append((len(cycles), data[b, g]))
            cycles.append(idle | {"rd_sample": b, "rd_group": g})
    params = {"BATCH": batch, "GROUPS": groups, "LANES": lanes, "WIDTH": w_,
              "SAMPLE_WIDTH": sw, "GROUP_WIDTH": gw, "FLAGS": flags}
    samples = _run("q4_12", "sample_buffer", params,
                   {"cycles": cycles, "outputs": ["rd_data", "rd_pos"]})
    seen = set()
    for i, want in checks:   # two registers: the read's and the output register
        got = _unpack(samples[i + 2]["rd_data"], lanes, w_)
        np.testing.assert_array_equal(got, want, err_msg=f"cycle {i}")
        pos = [(samples[i + 2]["rd_pos"] >> j) & 1 for j in range(lanes)]
        assert pos == [int(flags and v > 0) for v in want], f"cycle {i}"
        seen.update(np.sign(want).tolist())
    assert seen == {-1, 0, 1}   # the flags were checked on words of each sign


@pytest.mark.parametrize(("fmt", "extra"), [("q4_12", 0), ("q4_12n", 0), ("q8_24", 0),
                                           ("q6_10", 0), ("q3_13", 0), ("q4_12s2", 0),
                                           ("q4_12", 9), ("q8_24", 5), ("q4_12s2", 3)])
def test_tanh_pwl(fmt, extra):
    """y = tanh_pwl(z) at every knot, beside them, at the extremes and at random; with a z
    ``extra`` bits wider than the format (an accumulator), y = tanh_pwl(sat(z)) for z over
    the whole wider range."""
    n = FORMATS[fmt]
    r = int(n.tanh_range * n.one)
    step = 1 << n.tanh_index_shift
    knots = np.arange(-r, r + 1, step)
    lo, hi = n.raw_min << extra, ((n.raw_max + 1) << extra) - 1   # z's range
    z = np.concatenate([knots, knots - 1, knots + 1, [n.raw_min, n.raw_max, 0, -1, 1],
                        [lo, hi, n.raw_min - 1, n.raw_max + 1],
                        np.random.default_rng(3).integers(n.raw_min, n.raw_max, 200),
                        np.random.default_rng(4).integers(lo, hi, 100 if extra else 0)])
    z = np.clip(z, lo, hi)
    lat = POST_MUL_LATENCY
    samples = _run(fmt, "tanh_pwl", {"LATENCY": lat, "IN_WIDTH": n.width + extra}, {
        "outputs": ["y"], "drain": lat + 1,
        "cycles": [{"en": 1, "z": _pack([v], n.width + extra)} for v in z]})
    got = np.array([_unpack(s["y"], 1, n.width)[0] for s in samples[lat:lat + len(z)]])
    np.testing.assert_array_equal(got, nx.tanh_pwl(nx.sat(z, n), n))


@pytest.mark.parametrize(("fmt", "latency", "out_reg", "mul18"),
                         [("q4_12", 3, 1, 0), ("q4_12n", 3, 1, 0), ("q8_24", 3, 1, 0),
                          ("q8_24n", 3, 1, 0), ("q8_24n", 2, 1, 0), ("q4_12", 1, 1, 0),
                          ("q8_24n", 2, 0, 0), ("q4_12", 1, 0, 0), ("q8_24", 3, 1, 1),
                          ("q8_24n", 3, 1, 1), ("q8_24", 2, 0, 1), ("q4_12", 3, 1, 1),
                          ("q8_24", 3, 1, "ecp5"), ("q4_12n", 3, 1, "ecp5"),
                          ("q8_24n", 2, 0, "ecp5")])
def test_fx_mul(fmt, latency, out_reg, mul18):
    """p = mul(a, b) + c, LATENCY cycles after a and b (c one cycle before a registered p,
    with an unregistered one); with ce low a stage holds. MUL18: the same from fx_mul18
    pieces (q8_24: 32-bit operands split in halves, where there is an M register); "ecp5":
    the pieces as MULT18X18D blocks (PECHAIN_ECP5_DSP, the block's simulation model)."""
    n = FORMATS[fmt]
    rng = np.random.default_rng(9)
    count = 300
    a, b = _raw(n, rng, count), _raw(n, rng, count)
    c = np.where(rng.random(count) < 0.5, 0, _raw(n, rng, count))
    pw = 2 * n.width - n.frac_bits
    valid = [int(rng.random() < 0.8) for _ in range(count)] + [0] * latency
    cycles = []
    for t in range(len(valid)):
        ce = sum(valid[t - s] << s for s in range(latency) if t - s >= 0)
        i = t - (latency - 1)   # the step whose c enters now (read at the output)
        cycles.append({"ce": ce,
                       "a": _pack([a[t] if t < count else 0], n.width),
                       "b": _pack([b[t] if t < count else 0], n.width),
                       "c": _pack([c[i] if 0 <= i < count else 0], pw)})
    params = {"A_WIDTH": n.width, "B_WIDTH": n.width, "FRAC": n.frac_bits,
              "NEAREST": int(n.rounding == "nearest"), "LATENCY": latency, "OUT_REG": out_reg,
              "MUL18": int(mul18 != 0)}
    samples = _run(fmt, "fx_mul", params, {"cycles": cycles, "outputs": ["p"],
                                           "drain": latency + 1}, ecp5_dsp=mul18 == "ecp5")
    want = nx.mul(a, b, n) + c
    held = None
    for t in range(count + latency):
        if t < count and valid[t]:
            held = want[t]
        elif not out_reg:  # no output register: c is only given for valid steps
            continue
        if held is not None and t + latency < len(samples) and t < count:
            assert _unpack(samples[t + latency]["p"], 1, pw)[0] == held, t


@pytest.mark.parametrize(("seed", "p_valid", "p_ready"), [(1, 1.0, 1.0), (2, 0.7, 0.5),
                                                         (3, 0.3, 0.9), (4, 0.9, 0.2)])
def test_axis_register(seed, p_valid, p_ready):
    """Every beat taken (s_tvalid with s_tready) leaves once and in order, with its tlast;
    without stalls a beat leaves one cycle after it entered, at full throughput."""
    rng = np.random.default_rng(seed)
    width, count = 40, 300
    data = rng.integers(0, 1 << width, size=count)
    last = rng.integers(0, 2, size=count)
    cycles = [{"rst": int(c < 2), "s_tvalid": int(c >= 2 and rng.random() < p_valid),
               "s_tdata": int(data[c]), "s_tlast": int(last[c]),
               "m_tready": int(rng.random() < p_ready)} for c in range(count)]
    cycles += [dict(cycles[-1], s_tvalid=0, m_tready=1) for _ in range(4)]
    samples = _run("q4_12", "axis_register", {"DATA_WIDTH": width},
                   {"cycles": cycles, "outputs": ["s_tready", "m_tvalid", "m_tdata", "m_tlast"]})
    # samples[c] shows the registers during cycle c, while cycles[c] is applied
    taken = [c for c, v in enumerate(cycles) if v["s_tvalid"] and samples[c]["s_tready"]]
    got = [(s["m_tdata"], s["m_tlast"]) for c, s in enumerate(samples)
           if c < len(cycles) and s["m_tvalid"] == 1 and cycles[c]["m_tready"]]
    assert got == [(int(data[c]), int(last[c])) for c in taken]
    if p_valid == 1.0 and p_ready == 1.0:
        assert taken == list(range(2, count))
        assert all(samples[c + 1]["m_tdata"] == data[c] for c in taken)


@pytest.mark.parametrize(("top", "params", "message"), [
    ("fx_mul", {"LATENCY": 4}, "fx_mul: LATENCY must be"),
    ("add_tree", {"TERMS": 10, "LEVELS": 1}, "add_tree: LEVELS too small"),
    ("pe_distributive", {"N": 5, "LEVELS": 0}, "N > 1 terms need an adder tree"),
])
def test_parameter_checks_report_errors(top, params, message, tmp_path):
    """A module built with parameters it cannot work with says so when simulation starts
    (the initial checks, which Verilator's lint, Yosys 0.23 and 0.71 accept: tests/test_rtl.py)."""
    require_iverilog()
    vvp = tmp_path / "a.vvp"
    sets = [f"-P{top}.{k}={v}" for k, v in params.items()]
    build = subprocess.run(["iverilog", "-g2012", "-s", top, *sets, "-o", str(vvp),
                            *map(str, _sources("q4_12"))], capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run(["vvp", "-n", str(vvp)], capture_output=True, text=True, timeout=60)
    assert message in run.stdout + run.stderr
