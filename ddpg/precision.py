"""The precision view of a sweep: per number format, what learning needs and what hardware buys.

A sweep whose runs use design configs of more than one number format (the precision sweep,
docs/precision.md) gets, in its report, one row per format with the generator's figures for
that design -- multipliers, DSP blocks of one product on xc7 and Stratix V, the K the design
config asked for (``k = "auto"``: chosen for its device), compute and job cycles from the
exact cycle model, the projected gradient time -- beside the learning figures per task
(runs solved over seeds, test success of the chosen checkpoint, episodes to it), and two
plots: success against word width, projected gradient jobs per second per DSP block against
word width.

Every hardware figure is recomputed from the design config text the run recorded
(``train.json``), so a report never depends on the configs still being on disk.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from generator.contract.files import atomic_path
from generator.contract.spec import spec_from_text
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate
from generator.hw.devices import FAMILIES, dsp_estimate

SUCCESS_PLOT = "precision-success.png"
SPEED_PLOT = "precision-speed.png"
_FAMILY = "stratix-v"  # the paper's part: the DSP unit of the speed-per-DSP figure


@dataclass(frozen=True)
class FormatFigures:
    """The generator's numbers for one design config (one format of the sweep)."""

    design: str
    int_bits: int
    frac_bits: int
    rounding: str
    k: str  # every pass's K ("6", or "critic_fwd1=12, ..." when they differ)
    k_source: str  # how K was set ("auto for DEVICE" or "config")
    multipliers: int
    multiplications: int  # per job
    per_product: dict[str, float]  # DSP blocks of one W x W product, per family
    dsp: dict[str, int]  # DSP blocks of the design, per family
    compute: int  # cycles
    job: int  # cycles, parameters streamed
    stream_bits: int
    clock_mhz: float

    @property
    def width(self) -> int:
        return self.int_bits + self.frac_bits

    @property
    def label(self) -> str:
        near = "" if self.rounding == "floor" else f" {self.rounding}"
        return f"Q{self.int_bits}.{self.frac_bits}{near}"

    @property
    def compute_us(self) -> float:
        return self.compute / self.clock_mhz

    @property
    def job_us(self) -> float:
        return self.job / self.clock_mhz

    @property
    def jobs_per_s_per_dsp(self) -> float:
        """Compute-bound gradient jobs per second per DSP block on the paper's family."""
        return 1e6 / self.compute_us / self.dsp[_FAMILY]


def figures(design: str, design_toml: str) -> FormatFigures:
    """The generator's figures of one recorded design config."""
    spec = spec_from_text(design_toml, source=f"{design} (the recorded design config)")
    d = elaborate(spec)
    rep = cycle_report(d.plan)
    ks = sorted({p.k for p in d.plan.passes})
    k = str(ks[0]) if len(ks) == 1 else ", ".join(f"{p.name}={p.k}" for p in d.plan.passes)
    source = f"auto for {d.choice.device or d.choice.family}" if d.choice else "config"
    width = spec.numeric.width
    return FormatFigures(
        design=design, int_bits=spec.numeric.int_bits, frac_bits=spec.numeric.frac_bits,
        rounding=spec.numeric.rounding,
        k=k, k_source=source, multipliers=d.plan.multipliers,
        multiplications=d.plan.multiplications_per_job,
        per_product={f: FAMILIES[f].per_multiplier(width) for f in ("xc7", _FAMILY)},
        dsp={f: dsp_estimate(d.plan, f) for f in ("xc7", _FAMILY)},
        compute=rep.compute, job=rep.job, stream_bits=spec.hardware.stream_bits,
        clock_mhz=spec.hardware.clock_mhz)


def formats(designs: dict[str, str]) -> list[FormatFigures]:
    """Figures per design (name -> recorded config text), widest format first; empty when
    the designs do not span two number formats (no precision section then)."""
    out = [figures(name, text) for name, text in sorted(designs.items())]
    if len({(f.int_bits, f.frac_bits) for f in out}) < 2:
        return []
    return sorted(out, key=lambda f: (-f.width, -f.int_bits, f.rounding, f.design))


def _fmt(x: float) -> str:
    return f"{x:g}" if x < 1 else f"{x:.0f}"


def hardware_table(figs: Sequence[FormatFigures]) -> str:
    lines = [
        "| format | bits | design | K | multipliers | DSP per product: xc7 / Stratix V "
        "| DSP48E1 (xc7) | Stratix-V DSP blocks | compute cycles | compute (us) "
        "| job at the stream (us) | gradient jobs/s per Stratix-V DSP block (compute) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for f in figs:
        lines.append(
            f"| {f.label} | {f.width} | {f.design} | {f.k} ({f.k_source}) | {f.multipliers} "
            f"| {_fmt(f.per_product['xc7'])} / {_fmt(f.per_product[_FAMILY])} "
            f"| {f.dsp['xc7']} | {f.dsp[_FAMILY]} | {f.compute} | {f.compute_us:.2f} "
            f"| {f.job_us:.2f} ({f.stream_bits}-bit) | {f.jobs_per_s_per_dsp:.0f} |")
    return "\n".join(lines) + "\n"


def learning_table(figs: Sequence[FormatFigures], runs: Sequence) -> str:
    """Per format, task and agent: runs solved / seeds, chosen test success, episodes to it."""
    by = {f.design: f for f in figs}
    cells: dict[tuple[str, str, str, str], list] = {}
    for r in runs:
        if r.design in by:
            cells.setdefault((r.task, r.backend, r.agent, r.design), []).append(r.summary)
    lines = ["| format | task | backend | agent | solved / seeds | test success of the chosen "
             "checkpoint: mean (min-max) | episodes to chosen: median |",
             "|---|---|---|---|---|---|---|"]
    order = {f.design: i for i, f in enumerate(figs)}
    for (task, backend, agent, design), ss in sorted(
            cells.items(), key=lambda kv: (kv[0][0], kv[0][1], kv[0][2], order[kv[0][3]])):
        t = np.array([s["chosen_test_success"] for s in ss], dtype=float)
        ep = np.median([s["chosen_checkpoint"] for s in ss])
        lines.append(f"| {by[design].label} | {task} | {backend} | {agent} | "
                     f"{sum(bool(s['solved']) for s in ss)} / {len(ss)} | {t.mean():.0%} "
                     f"({t.min():.0%}-{t.max():.0%}) | {ep:.0f} |")
    return "\n".join(lines) + "\n"


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def plots(figs: Sequence[FormatFigures], runs: Sequence, out_dir: Path) -> list[Path]:
    """Success against word width (per task and backend: mean chosen test success, the
    runs' min-max as a bar) and projected jobs/s per DSP block against word width."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by = {f.design: f for f in figs}
    # one series per task, backend, agent and rounding; a point per format (formats of one
    # width side by side)
    series: dict[tuple[str, str, str, str], dict[tuple[int, int], list[float]]] = {}
    for r in runs:
        if r.design in by:
            f = by[r.design]
            series.setdefault((r.task, r.backend, r.agent, f.rounding), {}).setdefault(
                (f.width, f.int_bits), []).append(r.summary["chosen_test_success"])
    fig, ax = plt.subplots(figsize=(7, 4))
    for (task, backend, agent, rounding), pts in sorted(series.items()):
        keys = sorted(pts)
        x = [w + 0.25 * (i - 4) for w, i in keys]
        y = [float(np.mean(pts[k])) for k in keys]
        lo = [y[i] - min(pts[k]) for i, k in enumerate(keys)]
        hi = [max(pts[k]) - y[i] for i, k in enumerate(keys)]
        ax.errorbar(x, y, yerr=[lo, hi], marker="o", capsize=3,
                    label=f"task {task}, {backend}, {rounding}, {agent}")
        for xi, yi, (w, i) in zip(x, y, keys, strict=True):
            ax.annotate(f"Q{i}.{w - i}", (xi, yi), fontsize=6, textcoords="offset points",
                        xytext=(3, -8))
    ax.axhline(0.8, color="grey", lw=0.5, ls="--")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("word width (bits)")
    ax.set_ylabel("test success of the chosen checkpoint")
    ax.set_title("success against word width (mean, min-max over seeds)")
    ax.legend(fontsize=6)
    success = out_dir / SUCCESS_PLOT
    _save(fig, success)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([f.width for f in figs], [f.jobs_per_s_per_dsp for f in figs], "o")
    points: dict[tuple[int, float], list[str]] = {}   # formats of one width share a point
    for f in figs:
        names = points.setdefault((f.width, f.jobs_per_s_per_dsp), [])
        if f"Q{f.int_bits}.{f.frac_bits}" not in names:
            names.append(f"Q{f.int_bits}.{f.frac_bits}")
    for (w, v), names in points.items():
        ax.annotate(", ".join(names), (w, v), fontsize=7, textcoords="offset points",
                    xytext=(4, 4))
    ax.set_xlabel("word width (bits)")
    ax.set_ylabel("gradient jobs/s per DSP block")
    ax.set_title("projected compute speed per Stratix-V DSP block")
    speed = out_dir / SPEED_PLOT
    _save(fig, speed)
    return [success, speed]


def section(runs: Sequence, out_dir: Path) -> str:
    """The report's precision section (empty when the runs have only one format)."""
    figs = formats({r.design: r.design_toml for r in runs})
    if not figs:
        return ""
    paths = plots(figs, runs, out_dir)
    return ("\n## Number formats\n\nThe generator's figures for each format's design "
            "(recomputed from the config each run recorded; cycles from the exact cycle "
            "model, time at the config's clock):\n\n" + hardware_table(figs) +
            "\nLearning per format:\n\n" + learning_table(figs, runs) + "\n" +
            "".join(f"![{p.stem}]({p.name})\n" for p in paths))
