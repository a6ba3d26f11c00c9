"""Hardware subcommands of ``python -m generator`` (generate, ...), registered by cli.py."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from generator.contract.errors import ConfigError
from generator.contract.spec import load_spec
from generator.emit.verilog import write_design
from generator.flow import synth
from generator.hw.autok import describe_choice
from generator.hw.cycles import cycle_report
from generator.hw.plan import Plan, build_plan

BACKENDS = ("verilog", "maxj", "both")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of at least 1")
    return value


def describe(plan: Plan) -> list[str]:
    """The plan's headline numbers, as printed by ``generate`` and the demo."""
    spec = plan.spec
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


def _cmd_generate(args: argparse.Namespace) -> int:
    if args.backend not in BACKENDS:
        raise ConfigError(f"unknown backend {args.backend!r}; allowed: {', '.join(BACKENDS)}")
    spec = load_spec(args.config)
    plan = build_plan(spec)
    out = Path(args.out) if args.out else Path("hw_out") / spec.name
    # the RTL and the manifest are always written: the report and synth read them
    written = write_design(plan, out)
    synth.merge_into_manifest(out)  # keeps synthesis results of this very design
    print(f"wrote {len(written)} RTL files, rtl/files.f and manifest.json to {out}")
    if args.backend in ("maxj", "both"):
        from generator.emit.maxj import write_maxj

        files = write_maxj(plan, out / "maxj")
        print(f"wrote {len(files)} MaxJ files to {out / 'maxj'} (NOT compiled: MaxCompiler is "
              "not available here; checked to parse as Java)")
    from generator.flow.report import write_report

    print(f"wrote {', '.join(str(p) for p in write_report(plan, out))}")
    for line in describe(plan) + describe_choice(spec):
        print(line)
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from generator.flow.report import write_report
    design = Path(args.design)
    plan = synth.plan_of_design(design)
    targets = args.target or ["xc7"]
    for t in targets:
        if t not in synth.TARGETS:
            raise ConfigError(f"unknown synthesis target {t!r}; allowed: "
                              f"{', '.join(synth.TARGETS)}")
    exe = synth.resolve_yosys(args.yosys)
    for t in targets:
        how = " per module" if args.per_module else ""
        print(f"yosys {t} ({exe}): {synth.TARGETS[t][0]}{how} ...", flush=True)
        res = synth.run_yosys(design, t, timeout=args.timeout, yosys=args.yosys,
                              per_module=args.per_module, jobs=args.jobs)
        print(f"  {res['dsp']:g} DSP ({res['dsp_unit']}), {res['lut']} LUT ({res['lut_unit']}), "
              f"{res['ff']} FF, {res['bram']:g} BRAM ({res['bram_unit']}); "
              f"{res['seconds']:.0f} s; stat -json in {design / 'synth' / t / 'stat.json'}")
        # after every target, so a long run's finished targets show at once
        synth.merge_into_manifest(design)
        reports = ", ".join(map(str, write_report(plan, design)))
        print(f"updated {design / 'manifest.json'} and {reports}", flush=True)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the hardware subcommands to the CLI's subparsers."""
    p = sub.add_parser("generate", help="emit the RTL of a design (rtl/, manifest.json)")
    p.add_argument("config", nargs="?", default="configs/paper.toml")
    p.add_argument("--out", help="output folder (default: hw_out/<design name>)")
    p.add_argument("--backend", default="both",
                   help="verilog, maxj (a MaxCompiler kernel + MAX4 manager in maxj/, never "
                        "compiled here) or both (default); rtl/ and the manifest are always "
                        "written")
    p.set_defaults(run=_cmd_generate)
    p = sub.add_parser("synth", help="resource counts of a generated design from Yosys")
    p.add_argument("design", help="a generated design folder (python -m generator generate)")
    p.add_argument("--target", action="append",
                   help=f"one of {', '.join(synth.TARGETS)}; repeat for several (default xc7)")
    p.add_argument("--timeout", type=float, default=None, help="seconds per Yosys run")
    p.add_argument("--per-module", action="store_true",
                   help="synthesise each module the top instantiates on its own (out of "
                        "context) and add them up: memory bounded by the largest module, "
                        "runs in parallel, no optimisation across those module boundaries")
    p.add_argument("--jobs", type=_positive_int, default=os.cpu_count() or 1,
                   help="parallel Yosys runs with --per-module (default: the CPU count)")
    p.add_argument("--yosys", default="yowasp",
                   help="yowasp (default: the PyPI WebAssembly build, at most 4 GiB of memory) "
                        "or a native Yosys command or path, e.g. yosys (make tools installs "
                        "Debian's); the paper design needs a native one")
    p.set_defaults(run=_cmd_synth)
