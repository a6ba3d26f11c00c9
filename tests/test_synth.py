"""Resource estimates from Yosys: stat -json parsing, the per-multiply DSP costs that auto K
uses, and ``python -m generator synth`` end to end on a very small design (the paper design
is synthesised by ``make synth``, never here: it takes far too long for a unit test)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import assert_cli_error, run_python

from generator.contract.spec import load_spec
from generator.flow.synth import classify, load_results, read_stat, yosys_executable
from generator.hw.devices import FAMILIES
from generator.hw.plan import build_plan

BASELINES = Path(__file__).resolve().parent / "baselines"
MICRO = (BASELINES / "micro.toml").read_text()  # a very small design: the baselines' own


def _run(*args, **kw):
    return run_python("-m", "generator", *args, timeout=900, **kw)


def test_classify_counts_cells_by_kind():
    xc7 = classify("xc7", {"DSP48E1": 4, "LUT2": 3, "LUT6": 5, "FDRE": 7, "FDSE": 1,
                           "RAMB18E1": 3, "RAMB36E1": 1, "SRL16E": 2, "CARRY4": 9, "IBUF": 5})
    assert (xc7["dsp"], xc7["lut"], xc7["ff"], xc7["bram"], xc7["lutram"]) == (4, 8, 8, 2.5, 2)
    cv = classify("cyclonev", {"MISTRAL_MUL27X27": 2, "MISTRAL_MUL18X18": 3, "MISTRAL_MUL9X9": 1,
                               "MISTRAL_ALUT6": 4, "MISTRAL_ALUT_ARITH": 2, "MISTRAL_FF": 6,
                               "MISTRAL_M10K": 1})
    assert (cv["dsp"], cv["lut"], cv["ff"], cv["bram"]) == (2 + 2 + 1, 6, 6, 1)


def test_lut_need_counts_the_lut_ram_sites():
    """A LUT RAM occupies LUT sites the LUT1-LUT6 count leaves out: a fit on LUTs must
    count them (RAM32M: a SLICEM's four LUTs; an MLAB: a LAB of ten ALMs)."""
    from generator.flow.resources import lut_need

    xc7 = {"lut": 100, "cells": {"LUT6": 100, "RAM32M": 10, "RAM64X1D": 3, "SRL16E": 2}}
    assert lut_need("xc7", xc7) == 100 + 40 + 6 + 2
    assert lut_need("cyclonev", {"lut": 50, "cells": {"MISTRAL_MLAB": 2}}) == 90
    assert lut_need("xc7", {"lut": 7}) == 7  # no cell counts: the LUTs alone


def test_read_stat_rejects_text_output(tmp_path):
    from generator.contract.errors import ConfigError

    (tmp_path / "s.json").write_text("=== design ===\n  Number of cells: 3\n")
    with pytest.raises(ConfigError, match="cannot read Yosys statistics"):
        read_stat(tmp_path / "s.json")


@pytest.mark.yosys
@pytest.mark.parametrize("target,command", [
    ("xc7", "synth_xilinx -family xc7 -top fx_mul"),
    ("cyclonev", "synth_intel_alm -family cyclonev -top fx_mul"),
])
def test_dsp_cost_of_one_multiply_is_what_yosys_maps(tmp_path, target, command):
    """The per-multiplier cost auto K uses for xc7 and Cyclone V, measured."""
    design = tmp_path / "d"
    (tmp_path / "c.toml").write_text(MICRO)
    assert _run("generate", str(tmp_path / "c.toml"), "--out", str(design)).returncode == 0
    work = tmp_path / "w"
    work.mkdir()
    shutil.copy(design / "rtl" / "fx_mul.sv", work)
    widths = (16, 24, 32)
    script = "read_verilog -sv fx_mul.sv; design -save base; " + " ".join(
        f"design -load base; chparam -set A_WIDTH {w} -set B_WIDTH {w} -set FRAC {w // 2} "
        f"fx_mul; {command}; tee -q -o s{w}.json stat -json;" for w in widths)
    proc = subprocess.run([str(yosys_executable()), "-q", "-p", script], cwd=work,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for w in widths:
        cells = read_stat(work / f"s{w}.json")
        if target == "xc7":
            blocks = cells.get("DSP48E1", 0)
        else:  # fractions of a variable-precision block
            blocks = (cells.get("MISTRAL_MUL27X27", 0) + cells.get("MISTRAL_MUL18X18", 0) / 2
                      + cells.get("MISTRAL_MUL9X9", 0) / 3)
        assert blocks == FAMILIES[target].per_multiplier(w), (w, cells)


@pytest.mark.yosys
def test_synth_cli_writes_counts_into_manifest_and_report(tmp_path):
    (tmp_path / "c.toml").write_text(MICRO)
    design = tmp_path / "micro"
    assert _run("generate", str(tmp_path / "c.toml"), "--out", str(design)).returncode == 0
    proc = _run("synth", str(design), "--target", "xc7")
    assert proc.returncode == 0, proc.stderr
    man = json.loads((design / "manifest.json").read_text())
    res = man["resources"]["yosys"]["xc7"]
    cells = read_stat(design / "synth" / "xc7" / "stat.json")
    assert res["cells"] == cells and res["dsp"] == cells["DSP48E1"]
    plan = build_plan(load_spec(tmp_path / "c.toml"))
    # every multiplier with two variable operands is a DSP48E1 (Yosys folds the ones by a
    # constant, e.g. the through-critic's -1/B error, into shifts)
    assert 0 < res["dsp"] <= plan.multipliers + 8
    assert res["ff"] > plan.param_words * 16 and res["lut"] > 0
    report = (design / "report.md").read_text()
    assert "Measured by Yosys" in report and f"| xc7 | {res['dsp']} DSP48E1" in report
    # a fresh generate of the same design keeps the measured counts
    assert _run("generate", str(tmp_path / "c.toml"), "--out", str(design)).returncode == 0
    assert json.loads((design / "manifest.json").read_text())["resources"]["yosys"]["xc7"] == res
    # but RTL that is no longer what was synthesised (a changed template or generator gives
    # the same config hash) makes the stored counts stale
    config_hash = man["config_hash"]
    assert set(load_results(design, config_hash)) == {"xc7"}
    rtl = design / "rtl" / "fx_mul.sv"
    text = rtl.read_text()
    rtl.write_text(text + "// changed\n")
    assert load_results(design, config_hash) == {}
    rtl.write_text(text)
    assert set(load_results(design, config_hash)) == {"xc7"}


@pytest.fixture(scope="module")
def micro_per_module(tmp_path_factory):
    """The micro design synthesised per module for xc7 (once for this file's tests; Cyclone V
    takes minutes more here, so its baseline is re-measured by ``make baselines`` only)."""
    tmp = tmp_path_factory.mktemp("micro")
    (tmp / "c.toml").write_text(MICRO)
    design = tmp / "micro"
    assert _run("generate", str(tmp / "c.toml"), "--out", str(design)).returncode == 0
    proc = _run("synth", str(design), "--target", "xc7", "--per-module", "--jobs", "2")
    assert proc.returncode == 0, proc.stderr
    return design


@pytest.mark.yosys
def test_synth_per_module_adds_up_the_modules(micro_per_module):
    """--per-module: every module the top instantiates synthesised on its own, the top with
    them as black boxes; the design's cells are the sum, and the multipliers (inside the
    modules, none across their boundaries) map to as many DSP48E1 as in the flat run."""
    design = micro_per_module
    doc = json.loads((design / "synth" / "xc7" / "stat.json").read_text())
    units = doc["units"]
    modules = {u["module"] for u in units.values()}
    # one unit per distinct module the top instantiates (the passes, the load buffers, the
    # sample buffers, a store per gradient, the m_axis register slice) and the top's own logic
    plan = build_plan(load_spec(design.parent / "c.toml"))
    top = (design / "rtl" / "pechain_top.sv").read_text()
    instances = re.findall(r"\bu_\w+\s*\(", top)
    assert len(instances) >= len(plan.passes) + len(plan.stores) + 2
    assert sum(u["instances"] for k, u in units.items() if k != "top") == len(instances)
    assert len(units) == len(modules)
    # no black-box instances in the sum, and I/O buffers only at the chip's top
    cells = doc["design"]["num_cells_by_type"]
    assert not [t for t in cells if t.startswith(("$paramod", "pass_"))]
    for key in units:
        unit = read_stat(design / "synth" / "xc7" / "units" / f"{key}.json")
        assert ("IBUF" in unit) == (key == "top"), key
    res = json.loads((design / "manifest.json").read_text())["resources"]["yosys"]["xc7"]
    for kind in ("dsp", "lut", "ff"):
        assert res[kind] == sum(u[kind] * u["instances"] for u in units.values()), kind
    assert res["flow"].startswith("per module:")
    # the per-module DSP count is the flat one (micro: 18, test_synth_cli_... checks flat)
    assert 0 < res["dsp"] <= plan.multipliers + 8
    assert res["dsp"] == sum(u["dsp"] for k, u in units.items() if k != "top")


@pytest.mark.yosys
def test_counts_stay_at_the_committed_baselines(micro_per_module):
    """A change that moves a small design's resource counts by more than the stated
    tolerance fails here, not in a document: re-measure with ``make baselines`` and commit
    the new tests/baselines/micro.json with the change that moved them on purpose."""
    base = json.loads((BASELINES / "micro.json").read_text())
    man = json.loads((micro_per_module / "manifest.json").read_text())
    assert man["config_hash"] == base["config_hash"], "tests/baselines/micro.toml changed"
    tol, slack = base["tolerance"], base["slack"]
    moved = []
    measured = man["resources"]["yosys"]
    assert "xc7" in measured and set(measured) <= set(base["targets"])
    for target, got in measured.items():
        want = base["targets"][target]
        for kind in ("dsp", "lut", "ff", "bram"):
            if abs(got[kind] - want[kind]) > max(tol * want[kind], slack):
                moved.append(f"{target} {kind}: {want[kind]} -> {got[kind]}")
        if got["yosys"] != want["yosys"]:
            moved.append(f"{target}: measured with {got['yosys']}, baseline {want['yosys']}")
    assert not moved, ("resource counts moved beyond the baseline's tolerance "
                       f"({tol:.0%}, at least {slack} cells): " + "; ".join(moved)
                       + " -- re-measure with 'make baselines' if that is intended")


@pytest.mark.parametrize("args,message", [
    (["synth", "{d}", "--target", "stratix-v"], "unknown synthesis target 'stratix-v'; "
                                                 "allowed: xc7, cyclonev, generic"),
    (["synth", "{tmp}/nothing"], "is not a generated design (no manifest.json)"),
    (["synth", "{d}", "--yosys", "no-such-yosys"], "Yosys 'no-such-yosys' not found"),
    (["synth", "{d}", "--per-module", "--jobs", "0"], "'0' is not a whole number >= 1"),
    (["generate", "configs/tiny.toml", "--out", "{tmp}/x", "--backend", "vhdl"],
     "unknown backend 'vhdl'"),
])
def test_cli_errors_exit_2(tmp_path, args, message):
    design = tmp_path / "d"
    if "{d}" in args:
        assert _run("generate", "configs/tiny.toml", "--out", str(design)).returncode == 0
    proc = _run(*[a.format(d=design, tmp=tmp_path) for a in args])
    assert_cli_error(proc, message)



def test_a_device_fits_only_when_every_resource_is_known_and_within_capacity():
    from generator.flow.resources import fit, fits, needs
    from generator.hw.devices import DEVICES

    xc7 = DEVICES["xc7vx690t"]
    assert fit(xc7, {"dsp": 3600, "lut": 433_200, "ff": 866_400, "bram": 1470})["verdict"] == "fits"
    over = fit(xc7, {"dsp": 3732, "lut": 596_483, "ff": 584_642, "bram": 0})
    assert over["over"] == ["dsp", "lut"] and over["verdict"].startswith("does NOT fit")
    # DSPs alone within capacity is not a fit
    dsp_only = fit(xc7, {"dsp": 100, "lut": None, "ff": None, "bram": None})
    assert dsp_only["unchecked"] == ["lut", "ff", "bram"] and "fits" not in dsp_only["verdict"]
    # Stratix V: DSP from the plan, the rest from the Cyclone V run (ALUTs against 2 per ALM)
    res = {"estimate": {"stratix-v": {"dsp": 1880}},
           "yosys": {"cyclonev": {"dsp": 2820, "lut": 660_000, "ff": 600_000, "bram": 900,
                                  "flow": "per module"}}}
    sv = needs(res)["stratix-v"]
    assert (sv["dsp"], sv["lut"], sv["ff"], sv["bram"], sv["alm_min"]) == (
        1880, 660_000, 600_000, 900, 330_000)
    verdicts = {f["device"]: f for f in fits(res)}
    assert verdicts["stratix-v-5sgsd8"]["over"] == ["lut"]  # 660,000 > 524,800 ALUTs
