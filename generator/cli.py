"""``python -m generator``: golden model, input sets and the demo from the command line.

Every user error (bad config, bad npz, bad path) prints one ``error:`` line and
exits with status 2; argparse does the same for malformed arguments.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from generator import __version__
from generator.contract.errors import run_cli
from generator.contract.golden import golden, reference
from generator.contract.npzio import load_job, save_job, save_outputs
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec

from . import hwcli


def _cmd_inputs(args: argparse.Namespace) -> int:
    spec = load_spec(args.config)
    save_job(args.out, make_job(spec, args.seed, full_range=args.full_range))
    print(
        f"wrote {args.out} ({'full-range' if args.full_range else 'realistic'}, seed {args.seed})"
    )
    return 0


def _cmd_golden(args: argparse.Namespace) -> int:
    spec = load_spec(args.config)
    job = load_job(spec, args.inputs)
    save_outputs(args.out, golden(spec, job))
    print(f"wrote {args.out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    spec = load_spec(args.config)
    n = spec.numeric
    job = make_job(spec, seed=args.seed)
    start = time.perf_counter()
    out = golden(spec, job)
    elapsed = time.perf_counter() - start
    ref = reference(spec, job, tanh="pwl")
    lsb = 1.0 / n.one
    print(f"pechain {__version__} -- design '{spec.name}' ({spec.config_hash()[:12]})")
    print(f"  actor  {' -> '.join(map(str, spec.actor_sizes))} (ReLU hidden, tanh out)")
    print(f"  critic {' -> '.join(map(str, spec.critic_sizes))} (ReLU hidden, linear out)")
    print(
        f"  batch {spec.batch}, {n.describe()}, tanh table {n.tanh_segments} segments on "
        f"[-{n.tanh_range:g}, {n.tanh_range:g})"
    )
    print(f"golden model, one realistic job (seed {args.seed}): {elapsed * 1e3:.2f} ms")
    print(f"  {'output':<18}{'shape':>12}{'max |golden - float| (LSB)':>30}")
    for key, raw in out.items():
        err = np.max(np.abs(raw / n.one - ref[key])) / lsb
        print(f"  {key:<18}{str(raw.shape):>12}{err:>30.1f}")
    print(f"  q as float: {np.array2string(out['q'] / n.one, precision=4)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m generator", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--version", action="version", version=f"pechain {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("inputs", help="write a random valid input set (npz)")
    p.add_argument("config")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--full-range", action="store_true", help="raw values over the whole range")
    p.add_argument("--out", required=True)
    p.set_defaults(run=_cmd_inputs)

    p = sub.add_parser("golden", help="run the golden model on an input npz")
    p.add_argument("config")
    p.add_argument("--inputs", required=True)
    p.add_argument("--out", required=True)
    p.set_defaults(run=_cmd_golden)

    p = sub.add_parser("demo", help="run the golden model on one job and summarise")
    p.add_argument("config", nargs="?", default="configs/paper.toml")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=_cmd_demo)

    hwcli.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_cli(build_parser(), argv)
