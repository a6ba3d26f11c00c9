"""The ordered build steps of ``python -m generator generate``, and refreshing a report.

1. elaborate the spec (auto-K once, the plan once);
2. write the RTL, ``rtl/files.f``, ``manifest.json`` and the clock constraints
   (``constraints/<top>.sdc`` and ``.xdc``; always: the report, synthesis, timing and
   cosimulation read them);
3. merge any stored synthesis and timing results of this very design into the manifest;
4. write the MaxJ kernel and manager (when asked for);
5. write the report from the design, the manifest and any measured timeline;
6. remove the generated files of an earlier design in the folder that this one did not
   write (see :data:`GENERATE_HELP`).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

from generator.contract.errors import ConfigError
from generator.contract.files import is_name
from generator.contract.spec import DesignSpec
from generator.emit.constraints import write_constraints
from generator.emit.maxj import maxj_files, write_maxj
from generator.emit.verilog import write_design
from generator.hw.cycles import cycle_report
from generator.hw.design import Design, elaborate
from generator.hw.manifest import MANIFEST, load_design

from . import synth, timing
from .report import load_timeline, write_report

BACKENDS = ("verilog", "maxj", "both")

GENERATE_HELP = (
    "Write a design folder: rtl/ (one .sv per module and files.f), manifest.json, maxj/ "
    "(--backend maxj or both) and the report (report.md, report.html, chain.svg). An existing "
    "folder of a generated design is brought up to date: the RTL and MaxJ files of an earlier "
    "design that this design does not write are removed (with --backend verilog the MaxJ of "
    "the same design is kept); measured results (synth/, timeline.json) stay and are used only "
    "if they were measured on this very design (same config hash). A folder that is not a "
    "generated design (no manifest.json) but holds any of those names is refused, so nothing "
    "of yours is overwritten.")
# what generate and the flows after it write into a design folder
_OUTPUT_NAMES = ("rtl", "maxj", "constraints", "timing", MANIFEST, "report.md", "report.html",
                 "chain.svg", "timeline.svg", "timeline.json", "synth", "sim_build")
_RTL_FILE = re.compile(r"rtl/[A-Za-z0-9_]+\.sv")


def _earlier_files(out: Path, spec: DesignSpec) -> tuple[set[Path], bool]:
    """The generated files an earlier ``generate`` left in ``out`` (RTL, MaxJ, the timeline
    figure), and whether they belong to another design. A ConfigError when ``out`` is not a
    design folder but holds names generate would overwrite."""
    if not out.is_dir():
        return set(), False  # new (or not a directory: write_design says so)
    manifest = out / MANIFEST
    if not manifest.exists():
        clash = sorted(n for n in _OUTPUT_NAMES if (out / n).exists())
        if clash:
            raise ConfigError(
                f"{out} is not a generated design folder (no {MANIFEST}) but holds "
                f"{', '.join(clash)}; generate would overwrite them: choose a new or empty "
                "folder for --out")
        return set(), False
    try:
        doc = json.loads(manifest.read_text(encoding="utf-8"))
        if not isinstance(doc, dict):
            raise ValueError("not a JSON object")
    except (OSError, ValueError) as err:
        raise ConfigError(f"{manifest} is damaged ({err}); remove the folder {out} or choose "
                          "another --out") from None
    old = {out / f for f in doc.get("files") or [] if isinstance(f, str)
           and _RTL_FILE.fullmatch(f)}
    spec_doc = doc.get("spec")
    name = spec_doc.get("name") if isinstance(spec_doc, dict) else None
    if is_name(name):  # (a hand-edited name never makes a path outside the folder)
        old |= {out / "maxj" / f for f in maxj_files(name)}
    old.add(out / "timeline.svg")
    return old, doc.get("config_hash") != spec.config_hash()


@dataclass(frozen=True)
class Generated:
    design: Design
    rtl: list[Path]
    maxj: list[Path]
    report: list[Path]


def generate(spec: DesignSpec, out: Path, backend: str = "both") -> Generated:
    """Every file of ``spec``'s design in ``out`` (steps 1-5 above)."""
    design = elaborate(spec)
    out = Path(out)
    earlier, other_design = _earlier_files(out, design.spec)
    rtl = write_design(design, out)
    constraints = write_constraints(design, out)
    maxj = write_maxj(design.plan, out / "maxj") if backend in ("maxj", "both") else []
    report = refresh_report(out, design)
    keep = {*rtl, *constraints, *maxj, *report}
    if not maxj and not other_design:  # --backend verilog: this design's MaxJ stays
        keep |= {out / "maxj" / f for f in maxj_files(design.spec.name)}
    for path in sorted(earlier - keep):
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        except OSError as err:
            raise ConfigError(f"cannot remove {path}, a file of the design generated there "
                              f"before: {err.strerror or err}") from None
    return Generated(design, rtl, maxj, report)


def refresh_report(folder: Path, design: Design | None = None) -> list[Path]:
    """Rewrite a design folder's report from its manifest and measured results (stored
    synthesis and timing results of this very design are merged into the manifest first)."""
    design = design or load_design(folder)
    synth.merge_into_manifest(folder)
    manifest = timing.merge_into_manifest(folder)
    timeline = load_timeline(folder, design.spec.config_hash())
    return write_report(design, folder, manifest, timeline)


def describe(design: Design) -> list[str]:
    """The design's headline numbers, as printed by ``generate`` and the demo."""
    plan, spec = design.plan, design.spec
    rep = cycle_report(plan)
    us = 1.0 / spec.hardware.clock_mhz
    lay = rep.layout
    lines = [f"PE chain: {len(plan.passes)} passes"]
    for p in plan.passes:
        deps = f" after {', '.join(p.deps)}" if p.deps else ""
        lines.append(
            f"  {p.name:<14} L={p.length:<4} K={p.k:<4} {p.groups:>4} cycles/sample  "
            f"{p.multipliers:>5} multipliers{deps}"
        )
    lines += [
        f"multipliers: {plan.multipliers}; multiplications per job: "
        f"{plan.multiplications_per_job}",
        f"compute: {rep.compute} cycles ({rep.compute * us:.2f} us at "
        f"{spec.hardware.clock_mhz:g} MHz); multiplier-bound ideal {rep.ideal:.1f} cycles, "
        f"ratio {rep.ratio:.3f}",
        f"job at {spec.hardware.stream_bits}-bit stream ({lay.words_per_beat} words/beat): "
        f"{rep.job} cycles ({rep.job * us:.2f} us); reusing parameters {rep.job_reuse} cycles "
        f"({rep.job_reuse * us:.2f} us)",
    ]
    return lines
