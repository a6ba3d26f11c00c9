"""The design report: written by generate from the plan, self-contained HTML, well-formed SVG,
and the per-pass activity timeline measured in simulation equal to the cycle model."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import pytest
from conftest import ROOT, run_python

from generator.contract.spec import load_spec
from generator.flow.report import predicted_issues, utilisation
from generator.hw.cycles import cycle_report
from generator.hw.plan import build_plan


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "tiny"
    proc = run_python("-m", "generator", "generate", "configs/tiny.toml", "--out", str(out),
                      timeout=120)
    assert proc.returncode == 0, proc.stderr
    return out


def test_generate_writes_the_report(tiny):
    plan = build_plan(load_spec(ROOT / "configs/tiny.toml"))
    rep = cycle_report(plan)
    md = (tiny / "report.md").read_text()
    for p in plan.passes:
        assert f"| {p.name} | " in md
    assert f"compute (parameters and minibatch loaded -> all results stored) | {rep.compute} |" \
        in md
    assert "![chain.svg](chain.svg)" in md and "Not measured yet" in md
    svg = ET.fromstring((tiny / "chain.svg").read_text())
    text = " ".join(t.text or "" for t in svg.iter("{http://www.w3.org/2000/svg}text"))
    for p in plan.passes:
        assert p.name in text and f"L = {p.length}, K = {p.k}:" in text
    assert text.count("D: distributive") >= len(plan.passes)
    assert "C: collective" in text and "O: outer product" in text


def test_html_is_self_contained(tiny):
    page = (tiny / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and page.count("<svg") == 1
    # nothing to fetch: no images, scripts, stylesheets or links to other files
    assert not re.search(r"<(img|script|link)\b", page)
    assert not re.search(r"\b(src|href)=", page)
    body = page.split("<svg", 1)[1].split("</svg>", 1)[0]
    ET.fromstring("<svg" + body + "</svg>")


@pytest.mark.rtl
def test_timeline_from_simulation_equals_the_cycle_model(tiny):
    proc = run_python("-m", "cosim", "timeline", str(tiny), timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    plan = build_plan(load_spec(ROOT / "configs/tiny.toml"))
    doc = json.loads((tiny / "timeline.json").read_text())
    assert doc["compute"] == cycle_report(plan).compute
    pred = predicted_issues(plan)
    assert {n: sorted(map(tuple, v)) for n, v in doc["issues"].items()} == \
        {n: sorted(map(tuple, v)) for n, v in pred.items()}
    u = utilisation(plan, doc["issues"], doc["compute"])
    # useful multiplier-cycles are exactly the job's multiplications
    assert u["useful"] * plan.multipliers * doc["compute"] == pytest.approx(
        plan.multiplications_per_job)
    assert u["useful"] <= u["occupied"] <= 1
    md = (tiny / "report.md").read_text()
    assert "They equal the cycle model's schedule cycle for cycle." in md
    assert "![timeline.svg](timeline.svg)" in md
    ET.fromstring((tiny / "timeline.svg").read_text())
    # a regenerated design keeps the measured timeline in its report
    run_python("-m", "generator", "generate", "configs/tiny.toml", "--out", str(tiny),
               check=True, timeout=120)
    assert "Multiplier utilisation implied" in (tiny / "report.md").read_text()
