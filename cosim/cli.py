"""``python -m cosim``: put jobs through a generated design's RTL.

``run`` streams one job from an npz file (the golden model's input format) through
the simulated hardware and writes its outputs, plus the measured cycle counts under
``cycles_compute`` and ``cycles_job``, to an npz file. ``demo`` generates a design,
runs one realistic job through the RTL and the golden model and compares them word
for word. User errors print one ``error:`` line and exit with status 2.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from generator.contract.errors import CliParser, ConfigError, run_cli, seed_int
from generator.contract.files import atomic_write_text, check_outputs, check_writable
from generator.contract.golden import golden
from generator.contract.npzio import load_job, save_outputs
from generator.contract.random_jobs import make_job
from generator.flow.build import describe, generate, refresh_report
from generator.hw.design import load_config
from generator.hw.manifest import load_design
from generator.hw.stream import cycle_budget, decode_result, encode_job, status_text, stream_layout

from .driver import run_jobs
from .sim import SIMULATORS, build


def _cmd_run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    waves = out.with_suffix(".vcd" if args.sim == "verilator" else ".fst") if args.waves else None
    check_outputs([("--out", out), *([("the waveform", waves)] if waves else [])],
                  [("--inputs", args.inputs)])
    check_writable(out, "--out")  # before the build and the simulation, which take minutes
    plan = load_design(args.design).plan
    job = load_job(plan.spec, args.inputs)
    b = build(args.design, args.sim, waves=args.waves)
    (run,) = run_jobs(b, plan, [(job, False)], waves_to=waves)
    if run.result.outputs is None:
        raise ConfigError(f"the hardware reported status {run.result.status} "
                          f"({status_text(run.result.status)})")
    arrays = dict(run.result.outputs)
    arrays["cycles_compute"] = np.array(run.result.compute_cycles)
    arrays["cycles_job"] = np.array(run.job_cycles)
    save_outputs(out, arrays)
    print(f"wrote {out}: compute {run.result.compute_cycles} cycles, job {run.job_cycles} cycles")
    if waves:
        print(f"wrote {waves}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    spec = load_config(args.config).spec
    out = Path(args.out) if args.out else Path("hw_out") / spec.name
    g = generate(spec, out)
    design, plan = g.design, g.design.plan
    print(f"generated {out} from {args.config} (rtl/, maxj/, manifest.json; the report: "
          f"{', '.join(str(p) for p in g.report if p.suffix in ('.md', '.html'))})")
    for line in describe(design):
        print("  " + line)
    print(f"building the RTL with {args.sim} (cached after the first time)", flush=True)
    b = build(out, args.sim)
    job = make_job(spec, seed=args.seed)
    first, again = run_jobs(b, plan, [(job, False), (job, True)])
    expected = golden(spec, job)
    words = sum(v.size for v in expected.values())
    ok = True
    for run in (first, again):
        got = run.result.outputs or {}
        bad = [k for k in expected if k not in got or not np.array_equal(got[k], expected[k])]
        ok = ok and not bad
    print(f"one realistic job (seed {args.seed}) through the RTL and the golden model:")
    print(f"  {words} result words, " + ("all equal, bit for bit" if ok else "MISMATCH"))
    mhz = spec.hardware.clock_mhz
    print(f"  measured compute: {first.result.compute_cycles} cycles "
          f"= {first.result.compute_cycles / mhz:.2f} us at {mhz:g} MHz (parameters and "
          "minibatch loaded -> all gradients ready)")
    print(f"  measured job: {first.job_cycles} cycles = {first.job_cycles / mhz:.2f} us "
          f"(first input beat -> last output beat, {spec.hardware.stream_bits}-bit stream)")
    print(f"  measured job reusing the loaded parameters: {again.job_cycles} cycles "
          f"= {again.job_cycles / mhz:.2f} us")
    return 0 if ok else 1


def _cmd_timeline(args: argparse.Namespace) -> int:
    from .sim import play

    design = Path(args.design)
    elaborated = load_design(design)
    plan = elaborated.plan
    b = build(design, args.sim)
    words = encode_job(plan, make_job(plan.spec, seed=args.seed))
    res = play(b, {"phases": [{"jobs": [words]}], "stall": None, "trace": [
        p.name for p in plan.passes], "cycle_budget": cycle_budget(plan, len(words))})
    result = decode_result(plan, res["frames"][0])
    if result.outputs is None:
        raise ConfigError(f"the hardware reported status {result.status}")
    lay = stream_layout(plan)
    # compute cycle 0 = the cycle after the job's last input beat
    t0 = res["in_starts"][0] + lay.header_beats + lay.param_beats + lay.batch_beats
    issues = {n: [[c - t0, s, g] for c, s, g in rows] for n, rows in res["trace"].items()}
    doc = {"config_hash": plan.spec.config_hash(), "seed": args.seed, "simulator": args.sim,
           "compute": result.compute_cycles, "issues": issues}
    atomic_write_text(design / "timeline.json", json.dumps(doc, indent=1, sort_keys=True) + "\n")
    busy = sum(len(v) for v in issues.values())
    print(f"wrote {design / 'timeline.json'}: {result.compute_cycles} compute cycles, "
          f"{busy} group issues over {len(issues)} passes")
    print(f"refreshed {', '.join(map(str, refresh_report(design, elaborated)))}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m cosim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run one job from an npz file through the RTL")
    p.add_argument("design", help="a generated design folder (python -m generator generate)")
    p.add_argument("--inputs", required=True,
                   help="input npz (python -m generator inputs); a job made for another "
                        "network or number format is refused")
    p.add_argument("--out", required=True, help="output npz (never the input file)")
    p.add_argument("--sim", choices=SIMULATORS, default="verilator")
    p.add_argument("--waves", action="store_true",
                   help="also write a waveform next to --out (.vcd with Verilator, .fst with "
                        "Icarus)")
    p.set_defaults(run=_cmd_run)
    p = sub.add_parser("demo", help="generate a design (as python -m generator generate: RTL, "
                                    "MaxJ, manifest, report) and check one job against the "
                                    "golden model")
    p.add_argument("config", nargs="?", default="configs/paper.toml")
    p.add_argument("--out", help="design folder (default: hw_out/<design name>)")
    p.add_argument("--sim", choices=SIMULATORS, default="verilator")
    p.add_argument("--seed", type=seed_int, default=0, help="a whole number >= 0")
    p.set_defaults(run=_cmd_demo)
    p = sub.add_parser("timeline", help="record which pass is busy in which cycle of one job "
                                        "(timeline.json, the design report)")
    p.add_argument("design", help="a generated design folder (python -m generator generate)")
    p.add_argument("--sim", choices=SIMULATORS, default="verilator")
    p.add_argument("--seed", type=seed_int, default=0, help="a whole number >= 0")
    p.set_defaults(run=_cmd_timeline)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), argv)
