"""Smoke test of ``python -m bench --quick``: it runs end to end and writes every file and
row the full benchmark writes (no timing is asserted; timings live in bench/results)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.rtl  # python -m bench --quick cosimulates the tiny design in Icarus

EXPECTED = [
    "pytorch gradient", "pytorch update",
    "golden job (fixed)", "float reference job", "update (fixed backend)",
    "update (float backend)", "host update around a job", "update (rtl backend)",
    "make generate (python -m generator generate)",
    "icarus throughput", "icarus build",
    "compute cycles (32-bit)", "job cycles (32-bit)", "job cycles (512-bit)",
    "projected compute (32-bit)", "projected job (32-bit)", "projected job (512-bit)",
    "host link transfer (32-bit job)", "projected job incl. host link (512-bit)",
    "ideal compute, same multipliers", "ideal compute, whole Stratix-V",
    "gradient speedup (col. 11 analogue)",
    "wall-clock to first successful checkpoint (fixed)",
    "wall-clock to first successful checkpoint (float)",
]


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> Path:
    if shutil.which("iverilog") is None:
        pytest.fail("iverilog is missing: run 'make tools' (CI installs it)")
    out = tmp_path_factory.mktemp("bench")
    proc = subprocess.run(
        [sys.executable, "-m", "bench", "--quick", "--strict", "--out", str(out),
         "--build-root", str(out / "build")],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return out


def test_quick_writes_json_with_every_row(quick: Path) -> None:
    res = json.loads((quick / "latest.json").read_text())
    assert res["meta"]["quick"] is True
    names = {r["name"] for r in res["rows"]}
    missing = [n for n in EXPECTED if n not in names]
    assert not missing, missing
    for r in res["rows"]:
        assert r["kind"] in ("measured", "cosim", "projected", "model", "ratio", "skipped")
        assert isinstance(r["conditions"], dict)
        if r["kind"] == "skipped":
            assert r["note"]
            assert "failed" not in r["note"], r
        else:
            assert r["value"] is not None or r.get("note"), r
        if "stats" in r:
            assert r["stats"]["n"] >= 1 and r["stats"]["min"] <= r["value"] <= r["stats"]["max"]
    # the cosimulated cycles are the cycle model's and the results bit-exact
    for r in res["rows"]:
        if r["section"] == "accelerator" and r["kind"] == "cosim":
            assert r["conditions"]["bit_exact_vs_golden"] is True
            assert r["conditions"]["cycles_equal_model"] is True
    assert {r["backend"] for r in res["training"]["runs"]} >= {"fixed", "float"}
    assert [p["hidden"] for p in res["scaling"]["hidden"]]


def test_quick_writes_markdown_and_plots(quick: Path) -> None:
    md = (quick / "latest.md").read_text()
    for title in ("Headline", "PyTorch baseline", "projected", "software paths",
                  "Cosimulation throughput", "Training", "Scaling"):
        assert title in md
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert {"scaling.png", "per_update.png", "training.png"} <= set(images)
    for name in images:
        assert (quick / name).stat().st_size > 1000
