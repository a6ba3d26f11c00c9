"""``python -m ddpg``: train, evaluate and export policies.

    python -m ddpg train --task A --backend fixed [--episodes 2000 --seed 0 --run-dir D]
                         [--distribution wide|paper]
    python -m ddpg evaluate RUN_DIR [RUN_DIR ...] [--validation 20 --test 50]
    python -m ddpg export CHECKPOINT --out firmware/build/ [--check]
    python -m ddpg sweep SWEEP_DIR --tasks A-F --seeds 0-4 --backends fixed,float
                         [--design CONFIG ...] [--grid NAME=V1,V2 ...] [--set NAME=VALUE ...]
                         [--episodes N] [--cpus N | --address RAY_ADDRESS]
    python -m ddpg report SWEEP_DIR [--out FILE]

User errors print one ``error:`` line and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path

from arm.dynamics import DYNAMICS_NAMES
from arm.tasks import DISTRIBUTION_NAMES, TASK_NAMES
from generator.contract.errors import CliParser, ConfigError, positive_int, run_cli, seed_int
from generator.contract.files import atomic_write_text, check_outputs, check_writable

from .backends import BACKEND_NAMES
from .train import LOCK, META, METRICS, STATE, TRAIN_DYNAMICS, TrainConfig, Trainer

_TRUE, _FALSE = ("1", "true", "yes", "on"), ("0", "false", "no", "off")


def _parse_set(items: list[str]) -> dict[str, object]:
    """``--set name=value`` overrides of any TrainConfig field, typed from its default."""
    known = {f.name: f for f in fields(TrainConfig)}
    out: dict[str, object] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or name not in known:
            raise ConfigError(
                f"--set {item!r}: expected NAME=VALUE with NAME one of: {', '.join(known)}"
            )
        default = getattr(TrainConfig, name)
        try:
            if text.lower() == "none" and name == "max_grad_norm":
                out[name] = None
            elif isinstance(default, bool):
                if text.lower() not in _TRUE + _FALSE:
                    raise ValueError
                out[name] = text.lower() in _TRUE
            elif isinstance(default, int):
                out[name] = int(text)
            elif isinstance(default, float) or default is None:
                out[name] = float(text)
            else:
                out[name] = text
        except ValueError:
            kind = {bool: "true or false", int: "a whole number",
                    float: "a number"}.get(type(default), "a number")
            raise ConfigError(f"--set {item!r}: {text!r} is not a valid {name} ({kind})"
                              ) from None
    if isinstance(out.get("task"), str):
        out["task"] = str(out["task"]).strip().upper()
    if isinstance(out.get("distribution"), str):
        out["distribution"] = str(out["distribution"]).strip().lower()
    return out


def _cmd_train(args: argparse.Namespace) -> int:
    overrides = _parse_set(args.set)
    overrides.update({f.name: getattr(args, f.name) for f in fields(TrainConfig)
                      if getattr(args, f.name, None) is not None})
    cfg = TrainConfig(**overrides)
    run_dir = args.run_dir or f"runs/{cfg.task}-{cfg.backend}-s{cfg.seed}"
    trainer = Trainer(cfg, run_dir)
    trainer.train(progress=not args.quiet)
    print(f"run directory: {run_dir}")
    print(f"parameters sha256: {trainer.parameter_hash()}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .evaluate import EVALUATION, MIN_TEST_STARTS, evaluate_run, table, write_evaluation

    if args.test < MIN_TEST_STARTS:
        raise ConfigError(f"--test {args.test}: the protocol's test set holds at least "
                          f"{MIN_TEST_STARTS} starts")

    if args.out:
        out = Path(args.out)
        check_writable(out, "--out")
        check_outputs([("--out", out)], [(f"a file of {d}", Path(d) / name)
                                         for d in args.run_dirs
                                         for name in (META, METRICS, STATE, LOCK, EVALUATION)])
    # everything is evaluated before anything is written
    summaries = [evaluate_run(d, validation_starts=args.validation, test_starts=args.test,
                              write=False, dynamics=args.dynamics) for d in args.run_dirs]
    text = table(summaries)
    print(text, end="")
    if args.out:
        atomic_write_text(args.out, text)
    for d, summary in zip(args.run_dirs, summaries, strict=True):
        write_evaluation(d, summary)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import CONTROL_ACTIONS, check_host_build, export, load_checkpoint

    check_outputs([("--out", args.out)], [("the checkpoint", args.checkpoint)])
    for path in export(args.checkpoint, args.out):
        print(f"wrote {path}")
    actions = load_checkpoint(args.checkpoint).spec.action_size
    if actions < CONTROL_ACTIONS:
        print(f"warning: the actor has {actions} actions; pechain_control_step and "
              f"control_loop.c use {CONTROL_ACTIONS} (4 servos and the magnet), so only "
              "pechain_policy_raw is usable with this design", file=sys.stderr)
    if args.check:
        for line in check_host_build(args.checkpoint, args.out):
            print(line)
    return 0


def _letters(text: str) -> tuple[str, ...]:
    """Tasks: ``A,C,E`` or a range ``A-F`` (either case)."""
    out: list[str] = []
    for part in text.upper().replace(" ", "").split(","):
        lo, sep, hi = part.partition("-")
        if sep and len(lo) == len(hi) == 1 and lo <= hi:
            out.extend(chr(c) for c in range(ord(lo), ord(hi) + 1))
        else:
            out.append(part)
    bad = [t for t in out if t not in TASK_NAMES]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown task {bad[0]!r}; tasks are "
                                         f"{', '.join(TASK_NAMES)}, as A,C or A-F")
    return tuple(dict.fromkeys(out))


def _seeds(text: str) -> tuple[int, ...]:
    """Seeds: ``0,3,7`` or a range ``0-4``."""
    out: list[int] = []
    for part in text.replace(" ", "").split(","):
        lo, sep, hi = part.partition("-")
        try:
            if sep:
                a, b = seed_int(lo), seed_int(hi)
                if a > b:
                    raise argparse.ArgumentTypeError(f"seed range {part!r} runs backwards")
                out.extend(range(a, b + 1))
            else:
                out.append(seed_int(part))
        except argparse.ArgumentTypeError as err:
            raise argparse.ArgumentTypeError(f"seeds {text!r}: {err} (seeds are whole numbers "
                                             ">= 0, as 0,2 or 0-4)") from None
    return tuple(dict.fromkeys(out))


def _backends(text: str) -> tuple[str, ...]:
    out = tuple(dict.fromkeys(b.strip().lower() for b in text.split(",")))
    bad = [b for b in out if b not in BACKEND_NAMES]
    if bad:
        raise argparse.ArgumentTypeError(f"unknown backend {bad[0]!r}; choose from "
                                         f"{', '.join(BACKEND_NAMES)}")
    return out


def _grid_axes(items: list[str]) -> tuple[tuple[str, tuple[object, ...]], ...]:
    """``--grid NAME=V1,V2``: a setting swept over its values (typed as ``--set``)."""
    axes: dict[str, tuple[object, ...]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not text:
            raise ConfigError(f"--grid {item!r}: expected NAME=VALUE,VALUE,...")
        try:
            values = [_parse_set([f"{name}={v.strip()}"])[name] for v in text.split(",")]
        except ConfigError as err:
            raise ConfigError(f"--grid {item!r}: {str(err).partition(': ')[2]}") from None
        axes[name] = tuple(dict.fromkeys(values))
    return tuple(axes.items())


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .evaluate import MIN_TEST_STARTS
    from .report import write_report
    from .sweep import Grid, sweep

    if args.test < MIN_TEST_STARTS:
        raise ConfigError(f"--test {args.test}: the protocol's test set holds at least "
                          f"{MIN_TEST_STARTS} starts")
    fixed = _parse_set(args.set)
    if args.episodes is not None:
        fixed["episodes"] = args.episodes
    grid = Grid(tasks=args.tasks, seeds=args.seeds, backends=args.backends,
                designs=tuple(dict.fromkeys(args.design or [TrainConfig.design])),
                axes=_grid_axes(args.grid), fixed=fixed, validation=args.validation,
                test=args.test)
    status = sweep(grid, args.sweep_dir, address=args.address, cpus=args.cpus)
    failed = [s for s in status.values() if s["status"] == "failed"]
    for s in failed:
        print(f"failed: {s['name']}: {s['error']}", file=sys.stderr)
    try:
        path, _ = write_report(args.sweep_dir)
        print(f"wrote {path}")
    except ConfigError as err:
        print(f"no report: {err}", file=sys.stderr)
    return 1 if failed else 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import write_report

    if args.out:
        check_writable(Path(args.out), "--out")
    path, text = write_report(args.sweep_dir, args.out)
    print(text, end="")
    print(f"wrote {path}")
    return 0


def _task(text: str) -> str:
    return text.strip().upper()  # task letters are case-insensitive, as in arm and Gymnasium


def build_parser() -> argparse.ArgumentParser:
    parser = CliParser(prog="python -m ddpg", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train DDPG on one arm task")
    p.add_argument("--task", type=_task, choices=TASK_NAMES, help="A to F (either case)")
    p.add_argument("--distribution", choices=DISTRIBUTION_NAMES,
                   help="where episodes start and end (default wide; paper: the paper's "
                        "exact tasks; docs/arm.md)")
    p.add_argument("--dynamics", choices=TRAIN_DYNAMICS,
                   help="the arm trained on: nominal (default) or randomized, a new arm drawn "
                        "each episode (docs/sim-to-real.md)")
    p.add_argument("--randomize", dest="dynamics", action="store_const", const="randomized",
                   help="the same as --dynamics randomized")
    p.add_argument("--backend", choices=BACKEND_NAMES)
    p.add_argument("--episodes", type=positive_int,
                   help="train until this many episodes are done (default 2000); a resumed "
                        "run may be given more, never fewer than it has trained")
    p.add_argument("--seed", type=seed_int, help="a whole number >= 0 (default 0)")
    p.add_argument("--design", help="design config (default configs/paper.toml)")
    p.add_argument("--run-dir", help="default runs/TASK-BACKEND-sSEED; an existing run resumes "
                                     "(with the same settings only); one process at a time")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a training setting, e.g. --set actor_lr=3e-5 or --set "
                        "checkpoint_every=50 (repeatable; every setting and its range: "
                        "docs/training.md)")
    p.set_defaults(run=_cmd_train)

    p = sub.add_parser("evaluate", help="the evaluation protocol on runs: a checkpoint chosen "
                                        "on validation starts, reported on test starts")
    p.add_argument("run_dirs", nargs="+")
    p.add_argument("--validation", type=positive_int, default=20,
                   help="validation starts per checkpoint, which choose it (default 20)")
    p.add_argument("--test", type=positive_int, default=50,
                   help="test starts per checkpoint, which report it (default 50, at least 50)")
    p.add_argument("--dynamics", choices=DYNAMICS_NAMES,
                   help="the arm the test starts run on (default: the one the run trained on; "
                        "the validation starts always do): nominal, randomized or the held-out "
                        "real-proxy; a test on another arm is written to "
                        "evaluation-DYNAMICS.json")
    p.add_argument("--out", help="also write the table to this markdown file")
    p.set_defaults(run=_cmd_evaluate)

    p = sub.add_parser("export", help="write the C policy for the robot's controller")
    p.add_argument("checkpoint")
    p.add_argument("--out", default="firmware/build", help="folder (default firmware/build)")
    p.add_argument("--check", action="store_true",
                   help="also build policy.c and control_loop.c with gcc -std=c99 -Wall "
                        "-Wextra -pedantic -Werror against host board_* hooks "
                        "(firmware/host_board.c) and check them bit for bit against the "
                        "golden actor")
    p.set_defaults(run=_cmd_export)

    p = sub.add_parser("sweep", help="a grid of training runs, each evaluated, as Ray tasks "
                                     "(local cores, or a cluster with --address)")
    p.add_argument("sweep_dir", help="the runs go in here, one directory each (a re-issued "
                                     "sweep skips finished runs and resumes the others)")
    p.add_argument("--tasks", type=_letters, default=TASK_NAMES, help="e.g. A,C or A-F "
                   "(default A-F)")
    p.add_argument("--seeds", type=_seeds, default=(0,), help="e.g. 0,2 or 0-4 (default 0)")
    p.add_argument("--backends", type=_backends, default=("fixed",),
                   help=f"of {', '.join(BACKEND_NAMES)}, e.g. fixed,float (default fixed)")
    p.add_argument("--design", action="append", help="a design config (repeatable: one run "
                   "each; default configs/paper.toml)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                   help="sweep a setting over values, e.g. --grid actor_lr=1e-4,3e-5 "
                        "(repeatable: the product)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a setting of every run (as ddpg train --set)")
    p.add_argument("--episodes", type=positive_int, help="episodes per run (default 2000)")
    p.add_argument("--validation", type=positive_int, default=20,
                   help="validation starts per checkpoint (default 20)")
    p.add_argument("--test", type=positive_int, default=50,
                   help="test starts per checkpoint (default 50, at least 50)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--cpus", type=positive_int,
                       help="local Ray: runs at a time (default: this machine's cores)")
    where.add_argument("--address", help="an existing Ray cluster (e.g. ray://head:10001 or "
                                         "auto); its workers need pechain installed and the "
                                         "sweep directory on a shared file system")
    p.set_defaults(run=_cmd_sweep)

    p = sub.add_parser("report", help="aggregate a sweep's evaluated runs: a table over seeds "
                                      "and learning curves")
    p.add_argument("sweep_dir")
    p.add_argument("--out", help="the table's file (default SWEEP_DIR/report.md; the plots "
                                 "go beside it)")
    p.set_defaults(run=_cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        return run_cli(build_parser(), argv)
    except KeyboardInterrupt:
        print("interrupted; run the same command again to resume", file=sys.stderr)
        return 130
