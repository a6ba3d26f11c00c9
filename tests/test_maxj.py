"""The MaxJ backend: every file parses as Java (tree-sitter), and its stream layout and its
multipliers come from the same plan as the Verilog. MaxCompiler itself is not available, so
nothing here (or anywhere) compiles the MaxJ."""

from __future__ import annotations

import json
import math

import pytest
import tree_sitter_java as tsj
from conftest import ROOT, run_python
from tree_sitter import Language, Parser

from generator.contract.layout import param_shapes
from generator.contract.spec import load_spec
from generator.emit.maxj import render_maxj
from generator.hw.plan import build_plan
from generator.hw.stream import stream_layout

PARSER = Parser(Language(tsj.language()))


def _errors(tree) -> list[tuple[int, int]]:
    out = []
    stack = [tree.root_node]
    while stack:
        n = stack.pop()
        if n.type == "ERROR" or n.is_missing:
            out.append(n.start_point)
        stack.extend(n.children)
    return out


def _text(node) -> str:
    return node.text.decode()


def _constants(tree) -> dict[str, object]:
    """``static final`` fields of the kernel: ints, strings and int/string arrays."""
    out: dict[str, object] = {}
    stack = [tree.root_node]
    while stack:
        n = stack.pop()
        stack.extend(n.children)
        if n.type != "field_declaration" or "final" not in _text(n).split("=")[0]:
            continue
        for d in n.children_by_field_name("declarator"):
            name = _text(d.child_by_field_name("name"))
            value = d.child_by_field_name("value")
            if value is None:
                continue
            if value.type == "decimal_integer_literal":
                out[name] = int(_text(value).rstrip("L"))
            elif value.type == "array_initializer":
                items = [c for c in value.named_children]
                if all(c.type == "string_literal" for c in items):
                    out[name] = [_text(c).strip('"') for c in items]
                elif all(c.type == "decimal_integer_literal" for c in items):
                    out[name] = [int(_text(c)) for c in items]
    return out


def _bound(for_node) -> int:
    cond = for_node.child_by_field_name("condition")
    assert cond is not None and cond.type == "binary_expression", _text(for_node)[:80]
    right = cond.child_by_field_name("right")
    assert right.type == "decimal_integer_literal", _text(cond)
    return int(_text(right))


def _multipliers_by_pass(text: str) -> dict[str, int]:
    """Multipliers the constructor instantiates: each fxMul (or tanhPwl, which holds one)
    call times the bounds of the generation-time loops around it, by pass block."""
    tree = PARSER.parse(text.encode())
    ctor = next(n for n in _walk(tree.root_node) if n.type == "constructor_declaration")
    marks = [(c.start_byte, _text(c).split()[3]) for c in _walk(ctor)
             if c.type == "line_comment" and _text(c).startswith("// ===== pass ")]
    out: dict[str, int] = {}
    for call in _walk(ctor):
        if call.type != "method_invocation" or _text(call.child_by_field_name("name")) not in (
                "fxMul", "tanhPwl"):
            continue
        count, up = 1, call.parent
        while up is not None and up != ctor:
            if up.type == "for_statement":
                count *= _bound(up)
            up = up.parent
        owner = [name for start, name in marks if start < call.start_byte][-1]
        out[owner] = out.get(owner, 0) + count
    return out


def _walk(node):
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(n.children))


@pytest.mark.parametrize("config", ["tiny", "paper", "two_hidden", "nearest", "odd"])
def test_every_file_parses_as_java_with_the_plans_structure(config):
    plan = build_plan(load_spec(ROOT / f"configs/{config}.toml"))
    files = render_maxj(plan)
    assert len(files) == 2
    for name, text in files.items():
        tree = PARSER.parse(text.encode())
        assert _errors(tree) == [], (name, _errors(tree)[:5])
        assert "NOT COMPILED" in text.split("*/", 1)[0], name
    kernel = next(t for n, t in files.items() if n.endswith("Kernel.maxj"))
    c = _constants(PARSER.parse(kernel.encode()))
    lay = stream_layout(plan)
    n = plan.spec.numeric
    assert (c["INT_BITS"], c["FRAC_BITS"], c["WIDTH"]) == (n.int_bits, n.frac_bits, n.width)
    assert (c["WORDS_PER_BEAT"], c["HEADER_BEATS"], c["PARAM_BEATS"], c["BATCH_BEATS"],
            c["STATUS_BEATS"], c["RESULT_BEATS"]) == (
        lay.words_per_beat, lay.header_beats, lay.param_beats, lay.batch_beats,
        lay.status_beats, lay.result_beats)
    assert (c["PARAM_WORDS"], c["BATCH_WORDS"], c["RESULT_WORDS"]) == (
        plan.param_words, plan.batch_words, plan.result_words)
    assert c["PARAM_KEYS"] == list(param_shapes(plan.spec))
    assert c["RESULT_KEYS"] == [st.key for st in plan.stores]
    assert c["PASS_NAMES"] == [p.name for p in plan.passes]
    assert c["PASS_K"] == [p.k for p in plan.passes]
    assert c["PASS_GROUPS"] == [p.groups for p in plan.passes]
    assert c["PASS_MULTIPLIERS"] == [p.multipliers for p in plan.passes]
    assert c["MULTIPLIERS"] == plan.multipliers
    # the arithmetic: the loops instantiate exactly the plan's multipliers, pass by pass
    assert _multipliers_by_pass(kernel) == {p.name: p.multipliers for p in plan.passes}


def test_the_parse_check_can_fail():
    bad = "class A { void f() { int x = ; DFEVar y = a === b; } }"
    assert _errors(PARSER.parse(bad.encode()))


def test_maxj_follows_the_plan_when_k_changes(tmp_path):
    text = (ROOT / "configs/tiny.toml").read_text().replace(
        "k = 2 ", 'k_pass = { actor_fwd1 = 5, critic_bwd1 = 1 }\nk = 2 ')
    (tmp_path / "c.toml").write_text(text)
    plan = build_plan(load_spec(tmp_path / "c.toml"))
    assert plan.pass_named("actor_fwd1").k == 5
    kernel = next(t for n, t in render_maxj(plan).items() if n.endswith("Kernel.maxj"))
    assert _multipliers_by_pass(kernel) == {p.name: p.multipliers for p in plan.passes}
    assert _constants(PARSER.parse(kernel.encode()))["PASS_GROUPS"] == [
        math.ceil(p.length / p.k) for p in plan.passes]


def test_generate_both_writes_the_verilog_and_maxj_of_one_plan(tmp_path):
    out = tmp_path / "tiny"
    proc = run_python("-m", "generator", "generate", "configs/tiny.toml", "--out", str(out),
                      "--backend", "both", timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "NOT compiled" in proc.stdout
    man = json.loads((out / "manifest.json").read_text())
    kernel = (out / "maxj/src/pechain/TinyKernel.maxj").read_text()
    c = _constants(PARSER.parse(kernel.encode()))
    beats = {s["section"]: s["beats"] for s in man["stream"]["input"] + man["stream"]["output"]}
    assert (beats["header"], beats["parameters"], beats["minibatch"], beats["status"],
            beats["results"]) == (c["HEADER_BEATS"], c["PARAM_BEATS"], c["BATCH_BEATS"],
                                  c["STATUS_BEATS"], c["RESULT_BEATS"])
    assert [x["key"] for x in man["stream"]["input"][1]["layout"]] == c["PARAM_KEYS"]
    assert [x["key"] for x in man["stream"]["output"][1]["layout"]] == c["RESULT_KEYS"]
    assert [p["multipliers"] for p in man["passes"]] == c["PASS_MULTIPLIERS"]
    assert (out / "maxj/src/pechain/TinyManager.maxj").is_file()
    proc = run_python("-m", "generator", "generate", "configs/tiny.toml", "--out",
                      str(tmp_path / "v"), "--backend", "verilog", timeout=120)
    assert proc.returncode == 0 and not (tmp_path / "v" / "maxj").exists()
