"""The ordered build steps of ``python -m generator generate``, and refreshing a report.

1. elaborate the spec (auto-K once, the plan once);
2. write the RTL, ``rtl/files.f``, ``manifest.json`` and the clock constraints
   (``constraints/<top>.sdc`` and ``.xdc``; always: the report, synthesis, timing and
   cosimulation read them);
3. merge any stored synthesis and timing results of this very design into the manifest;
4. write the MaxJ kernel and manager (when asked for);
5. write the report from the design, the manifest and any measured timeline.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from generator.contract.spec import DesignSpec
from generator.emit.constraints import write_constraints
from generator.emit.maxj import write_maxj
from generator.emit.verilog import write_design
from generator.hw.cycles import cycle_report
from generator.hw.design import Design, elaborate
from generator.hw.manifest import load_design

from . import synth, timing
from .report import load_timeline, write_report

BACKENDS = ("verilog", "maxj", "both")


@dataclass(frozen=True)
class Generated:
    design: Design
    rtl: list[Path]
    maxj: list[Path]
    report: list[Path]


def generate(spec: DesignSpec, out: Path, backend: str = "both") -> Generated:
    """Every file of ``spec``'s design in ``out`` (steps 1-5 above)."""
    design = elaborate(spec)
    rtl = write_design(design, out)
    write_constraints(design, out)
    maxj = write_maxj(design.plan, out / "maxj") if backend in ("maxj", "both") else []
    return Generated(design, rtl, maxj, refresh_report(out, design))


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
