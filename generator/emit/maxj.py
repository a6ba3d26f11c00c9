"""MaxJ backend: a MaxCompiler kernel and a MAX4 manager for the same PE chain as the RTL.

NOT COMPILED: MaxCompiler is not available to this project, so the output has never been
built by it. What is checked (tests/test_maxj.py): every file parses as Java (tree-sitter),
its stream layout constants are the plan's (the same :func:`generator.hw.stream.stream_layout`
the Verilog top and the host use), and the multipliers its generation-time loops
instantiate, pass by pass and PE by PE, are the plan's multiplier groups.

The kernel mirrors the RTL's structure, not its exact timing: one sequencer per pass
(group and sample counters, a done count LATENCY ticks behind), parameters and the
minibatch held in registers loaded from the input stream, the distributive PE as K dot
products, the collective PE and the gradient stores as accumulators, the post operations
once per sample, and the results streamed out in output-key order after the status words.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import jinja2

from generator import __version__
from generator.contract.files import atomic_write_text
from generator.contract.layout import param_shapes
from generator.contract.numerics import quantize_scalar, tanh_table
from generator.hw.cycles import compute_cycles
from generator.hw.plan import Operand, Pass, Plan, operand_len
from generator.hw.postops import post_kind
from generator.hw.stream import STATUS_WORDS, stream_layout

from .templating import template_environment

TEMPLATES = "maxj"  # templates/maxj/, packaged as generator.templates
PACKAGE = "pechain"


def class_prefix(name: str) -> str:
    """``two_hidden`` -> ``TwoHidden`` (a Java identifier)."""
    parts = [p for p in re.split(r"[^0-9A-Za-z]+", name) if p]
    s = "".join(p[:1].upper() + p[1:] for p in parts) or "Design"
    return s if s[0].isalpha() else "D" + s


def ident(name: str) -> str:
    """``critic.w0`` / ``grad.actor.b1`` -> a Java identifier fragment."""
    return re.sub(r"[^0-9A-Za-z]", "_", name)


def _segments(op: Operand) -> dict[str, Any]:
    return {"buffers": [s.buffer for s in op], "starts": [s.start for s in op],
            "lengths": [s.length for s in op], "relu": [s.relu for s in op],
            "consts": [s.const for s in op], "n": operand_len(op)}


def _pass_context(p: Pass) -> dict[str, Any]:
    groups = p.multiplier_groups()
    ctx: dict[str, Any] = {
        "name": p.name, "id": ident(p.name), "net": p.net, "length": p.length, "k": p.k,
        "groups": p.groups, "latency": p.latency, "deps": list(p.deps),
        "multipliers": p.multipliers, "multiplier_groups": groups,
        "store": p.store, "mask_buffer": p.mask_buffer,
        "source": None, "mask_dot": None, "collective": None,
        "outer_sk": [], "outer_ks": [], "bias": [b.grad for b in p.bias], "post": [],
    }
    for key, dot in (("source", p.source), ("mask_dot", p.mask_dot)):
        if dot:
            ctx[key] = {"matrix": dot.tap.matrix, "by": dot.tap.by, "col0": dot.tap.col0,
                        "bias": dot.bias, "x": _segments(dot.x), "n": dot.n}
    if p.collective:
        c = p.collective
        ctx["collective"] = {"matrix": c.tap.matrix, "by": c.tap.by, "col0": c.tap.col0,
                             "m": c.m, "out": c.out, "bias": c.bias, "relu_in": c.relu_in}
    for o in p.outer_sk:
        ctx["outer_sk"].append({"grad": o.grad, "x": _segments(o.x), "n": operand_len(o.x)})
    for o in p.outer_ks:
        ctx["outer_ks"].append({"grad": o.grad, "d": _segments(o.d), "x": _segments(o.x),
                                "n": operand_len(o.d)})
    for q in p.post:
        ctx["post"].append({"kind": q.kind, "ins": list(q.ins), "out": q.out,
                            "length": q.length, "bias_grad": q.bias_grad, "const": q.const,
                            "multipliers": q.multipliers,
                            "stores_q": post_kind(q.kind).stores_q})
    return ctx


def context(plan: Plan) -> dict[str, Any]:
    """Everything the MaxJ templates read, all from ``plan``."""
    spec, n = plan.spec, plan.spec.numeric
    lay = stream_layout(plan)
    shapes = param_shapes(spec)
    acc_bits = max(2 * n.width - n.frac_bits + math.ceil(math.log2(spec.max_fan_in + 1)) + 1,
                   n.width + 1)
    return {
        "version": __version__, "config_name": spec.name, "config_hash": spec.config_hash(),
        "package": PACKAGE, "cls": class_prefix(spec.name),
        "int_bits": n.int_bits, "frac_bits": n.frac_bits, "width": n.width,
        "nearest": n.rounding == "nearest", "acc_int_bits": acc_bits - n.frac_bits,
        "batch": spec.batch, "state_size": spec.state_size, "action_size": spec.action_size,
        "clock_mhz": spec.hardware.clock_mhz,
        "layout": lay, "status_words": STATUS_WORDS,
        "param_words": plan.param_words, "batch_words": plan.batch_words,
        "result_words": plan.result_words,
        "params": [{"key": k, "id": ident(k), "rows": s[0], "cols": s[1] if len(s) > 1 else 1}
                   for k, s in shapes.items()],
        "batch_keys": [{"key": "s", "cols": spec.state_size}, {"key": "a",
                                                               "cols": spec.action_size},
                       {"key": "y", "cols": 1}],
        "stores": [{"key": st.key, "id": ident(st.key), "rows": st.rows, "cols": st.cols}
                   for st in plan.stores],
        "buffers": [{"name": b.name, "id": ident(b.name), "length": b.length,
                     "owner": b.owner} for b in plan.buffers.values() if b.owner != "batch"],
        "passes": [_pass_context(p) for p in plan.passes],
        "multipliers": plan.multipliers, "compute": compute_cycles(plan),
        "tanh_table": [int(v) for v in tanh_table(n)],
        "tanh_shift": n.tanh_index_shift, "tanh_offset": int(n.tanh_range * n.one),
        "one": n.one, "raw_min": n.raw_min, "raw_max": n.raw_max,
        "minus_one_over_b": -quantize_scalar(1.0 / spec.batch, n),
    }


def _environment() -> jinja2.Environment:
    return template_environment(TEMPLATES)


_FILES = (("Kernel", "kernel.maxj.j2"), ("Manager", "manager.maxj.j2"))


def maxj_files(design_name: str) -> list[str]:
    """The files (relative to ``maxj/``) :func:`render_maxj` writes for a design's name."""
    cls = class_prefix(design_name)
    return [f"src/{PACKAGE}/{cls}{stem}.maxj" for stem, _ in _FILES]


def render_maxj(plan: Plan) -> dict[str, str]:
    """File name (relative to ``maxj/``) -> text."""
    ctx = context(plan)
    env = _environment()
    cls = ctx["cls"]
    out = {}
    for name, (stem, template) in zip(maxj_files(plan.spec.name), _FILES, strict=True):
        out[name] = env.get_template(template).render(file_name=f"{cls}{stem}.maxj",
                                                      template=template, **ctx)
    return out


def write_maxj(plan: Plan, out: str | Path) -> list[Path]:
    """Write the MaxJ files under ``out`` (each atomically: never half a file)."""
    out_dir = Path(out)
    return [atomic_write_text(out_dir / name, text)
            for name, text in render_maxj(plan).items()]
