"""``python -m ddpg``: train, evaluate and export policies.

    python -m ddpg train --task A --backend fixed [--episodes 2000 --seed 0 --run-dir D]
    python -m ddpg evaluate RUN_DIR [RUN_DIR ...]
    python -m ddpg export CHECKPOINT --out firmware/build/

User errors print one ``error:`` line and exit with status 2.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path

from arm.tasks import TASK_NAMES
from generator.contract.errors import ConfigError, run_cli

from .backends import BACKEND_NAMES
from .train import TrainConfig, Trainer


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
                out[name] = text.lower() in ("1", "true", "yes")
            elif isinstance(default, int):
                out[name] = int(text)
            elif isinstance(default, float) or default is None:
                out[name] = float(text)
            else:
                out[name] = text
        except ValueError:
            raise ConfigError(f"--set {item!r}: {text!r} is not a valid {name}") from None
    return out


def _cmd_train(args: argparse.Namespace) -> int:
    overrides = _parse_set(args.set)
    overrides.update({f.name: getattr(args, f.name) for f in fields(TrainConfig)
                      if getattr(args, f.name, None) is not None})
    cfg = TrainConfig(**overrides)
    run_dir = args.run_dir or f"runs/{cfg.task}-{cfg.backend}-s{cfg.seed}"
    Trainer(cfg, run_dir).train(progress=not args.quiet)
    print(f"run directory: {run_dir}")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from .evaluate import evaluate_run, table

    summaries = [evaluate_run(d, starts=args.starts) for d in args.run_dirs]
    text = table(summaries)
    print(text, end="")
    if args.out:
        Path(args.out).write_text(text)
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from .export import export

    for path in export(args.checkpoint, args.out):
        print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m ddpg", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train DDPG on one arm task")
    p.add_argument("--task", choices=TASK_NAMES)
    p.add_argument("--backend", choices=BACKEND_NAMES)
    p.add_argument("--episodes", type=int)
    p.add_argument("--seed", type=int)
    p.add_argument("--design", help="design config (default configs/paper.toml)")
    p.add_argument("--run-dir", help="default runs/TASK-BACKEND-sSEED; an existing run resumes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a training setting, e.g. --set actor_lr=3e-5 (repeatable)")
    p.set_defaults(run=_cmd_train)

    p = sub.add_parser("evaluate", help="evaluate every checkpoint of runs (Table I)")
    p.add_argument("run_dirs", nargs="+")
    p.add_argument("--starts", type=int, default=20)
    p.add_argument("--out", help="also write the table to this markdown file")
    p.set_defaults(run=_cmd_evaluate)

    p = sub.add_parser("export", help="write the C policy for the robot's controller")
    p.add_argument("checkpoint")
    p.add_argument("--out", default="firmware/build")
    p.set_defaults(run=_cmd_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        return run_cli(build_parser(), argv)
    except KeyboardInterrupt:
        print("interrupted; run the same command again to resume", file=sys.stderr)
        return 130
