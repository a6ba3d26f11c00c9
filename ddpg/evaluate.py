"""Evaluate every checkpoint of a run deterministically: the paper's Table I, per run.

Each checkpoint's policy (noise-free; the fixed-point policy for the ``fixed`` and
``rtl`` backends, float for ``float``) runs from the same 20 randomised starts. A
checkpoint succeeds when it solves at least 80% of them; the run's task counts as
solved at its first successful checkpoint.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arm.tasks import TASK_NAMES
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text

from .backends import BACKENDS
from .checkpoint import load_checkpoint, run_checkpoints
from .policy import policy_for
from .train import META, make_env, read_metrics

EVALUATION = "evaluation.json"  # written into each evaluated run directory
EVAL_STARTS = 20
SOLVED_RATE = 0.8
EVAL_SEED_BASE = 1_000_000  # far from the training episodes' seeds


@dataclass
class CheckpointResult:
    episode: int
    success_rate: float
    mean_return: float


def evaluate_policy(task: str, act, starts: int = EVAL_STARTS) -> tuple[float, float]:
    """Success rate and mean return of ``act(obs) -> action`` over seeded starts."""
    if not isinstance(starts, int) or isinstance(starts, bool) or starts < 1:
        raise ConfigError(f"the number of starts must be a whole number >= 1, got {starts!r}")
    env = make_env(task)
    wins, returns = 0, []
    for i in range(starts):
        obs, _ = env.reset(seed=EVAL_SEED_BASE + i)
        total, info = 0.0, {}
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            if terminated or truncated:
                break
        wins += bool(info.get("is_success", False))
        returns.append(total)
    env.close()
    return wins / starts, float(np.mean(returns))


def _run_config(run: Path) -> dict:
    meta_path = run / META
    if not meta_path.is_file():
        raise ConfigError(f"{run} is not a training run directory (no {META})")
    try:
        cfg = json.loads(meta_path.read_text(encoding="utf-8"))["config"]
        task, backend, seed = cfg["task"], cfg["backend"], cfg["seed"]
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{meta_path} is damaged ({type(err).__name__}: {err})") from None
    if task not in TASK_NAMES or backend not in BACKENDS or not isinstance(seed, int):
        raise ConfigError(f"{meta_path} is damaged (task {task!r}, backend {backend!r}, seed "
                          f"{seed!r})")
    return cfg


def write_evaluation(run_dir: str | Path, summary: dict) -> Path:
    """``evaluation.json`` of a run, written atomically."""
    return atomic_write_text(Path(run_dir) / EVALUATION, json.dumps(summary, indent=2) + "\n")


def evaluate_run(run_dir: str | Path, starts: int = EVAL_STARTS, write: bool = True) -> dict:
    """Every checkpoint of a run from the same ``starts`` seeded starts; with ``write``, the
    summary also goes to the run's ``evaluation.json``."""
    run = Path(run_dir)
    if not isinstance(starts, int) or isinstance(starts, bool) or starts < 1:
        raise ConfigError(f"the number of starts must be a whole number >= 1, got {starts!r}")
    cfg = _run_config(run)
    checkpoints = run_checkpoints(run)
    if not checkpoints:
        raise ConfigError(f"{run} has no checkpoints yet")
    metrics = read_metrics(run)
    wall = {m["episode"] + 1: m["wall_s"] for m in metrics}
    results = []
    for path in checkpoints:
        ckpt = load_checkpoint(path)
        rate, ret = evaluate_policy(cfg["task"], policy_for(cfg["backend"], ckpt.spec,
                                                            ckpt.actor), starts)
        results.append(CheckpointResult(ckpt.episode, rate, ret))
    first = next((r for r in results if r.success_rate >= SOLVED_RATE), None)
    best = max(results, key=lambda r: (r.success_rate, r.mean_return))
    summary = {
        "run": run.name, "task": cfg["task"], "backend": cfg["backend"], "seed": cfg["seed"],
        "solved": first is not None,
        "episodes_to_solve": first.episode if first else None,
        "wall_s_to_solve": wall.get(first.episode) if first else None,
        "wall_s_total": metrics[-1]["wall_s"] if metrics else None,
        "episodes_trained": len(metrics),
        "best_checkpoint": best.episode, "best_success_rate": best.success_rate,
        "checkpoints": [r.__dict__ for r in results], "starts": starts,
    }
    if write:
        write_evaluation(run, summary)
    return summary


def table(summaries: list[dict]) -> str:
    """Markdown table in the spirit of the paper's Table I."""
    lines = [
        "| run | task | backend | seed | solved | episodes to first successful checkpoint "
        "| wall-clock to it (s) | training wall-clock (s) | best checkpoint (success) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        to_solve = s["episodes_to_solve"] if s["solved"] else "-"
        wall = f"{s['wall_s_to_solve']:.0f}" if s["wall_s_to_solve"] is not None else "-"
        total = f"{s['wall_s_total']:.0f}" if s["wall_s_total"] is not None else "-"
        lines.append(
            f"| {s['run']} | {s['task']} | {s['backend']} | {s['seed']} | "
            f"{'yes' if s['solved'] else 'no'} | {to_solve} | {wall} | {total} | "
            f"ep {s['best_checkpoint']} ({s['best_success_rate']:.0%}) |"
        )
    return "\n".join(lines) + "\n"
