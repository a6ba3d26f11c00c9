"""The evaluation protocol: choose a checkpoint on validation starts, report it on test starts.

Every checkpoint's policy (noise-free; the fixed-point policy for the ``fixed`` and ``rtl``
backends, float for ``float``) runs from two fixed sets of starts of the run's task and
start distribution (docs/training.md, *Evaluation*):

* the **validation set** (20 starts by default) chooses the checkpoint: the highest
  validation success rate, then the highest mean validation return, then the earliest;
* the **test set** (50 starts by default, at least 50 from the command line) reports it.
  The test success of the chosen checkpoint is the run's result; the run is **solved** when
  it is >= 80%. Also reported: the final policy's test success and the **stability**, the
  share of the checkpoints after the first one with >= 80% test success that also reach it.

The paper's figure (the best checkpoint, scored on the same starts that chose it) is kept
as a labelled secondary column: the best validation success.

Training and demonstration episodes use 32-bit env seeds (:func:`ddpg.train.episode_seed`);
the validation seeds are ``2**32 + i`` and the test seeds ``2**32 + 10**9 + i``, so the
three sets are disjoint by construction.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from arm.dynamics import DYNAMICS_NAMES
from arm.tasks import DISTRIBUTION_NAMES, TASK_NAMES
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text

from .backends import BACKENDS
from .checkpoint import load_checkpoint, run_checkpoints
from .policy import policy_for
from .provenance import environment_record, single_threaded
from .train import META, TRAIN_DYNAMICS, make_env, read_metrics, saved_config

EVALUATION = "evaluation.json"  # written into each evaluated run directory
SOLVED_RATE = 0.8
VALIDATION_STARTS = 20
TEST_STARTS = 50
MIN_TEST_STARTS = 50  # the protocol's smallest test set (the command line holds to it)
#: Training's env seeds are 32-bit, so every seed from here on is one training never saw.
EVAL_SEED_BASE = 2**32
VALIDATION_SEED_BASE = EVAL_SEED_BASE
TEST_SEED_BASE = EVAL_SEED_BASE + 10**9
#: Runs recorded before the start distributions existed trained on the paper's tasks.
LEGACY_DISTRIBUTION = "paper"

Policy = Callable[[np.ndarray], np.ndarray]


def _count(value: object, what: str, least: int = 1) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < least:
        raise ConfigError(f"the number of {what} starts must be a whole number >= {least}, "
                          f"got {value!r}")
    return value


SEED_BASES = {"validation": VALIDATION_SEED_BASE, "test": TEST_SEED_BASE}


def seed_set(kind: str, starts: int) -> range:
    """The env seeds of the first ``starts`` starts of the ``validation`` (up to 10**9) or
    ``test`` set."""
    if kind not in SEED_BASES:
        raise ValueError(f"kind must be one of {', '.join(SEED_BASES)}, got {kind!r}")
    if kind == "validation" and isinstance(starts, int) and starts > 10**9:
        raise ConfigError(f"the validation set holds at most 10**9 starts, got {starts}")
    return range(SEED_BASES[kind], SEED_BASES[kind] + _count(starts, kind))


@dataclass(frozen=True)
class Score:
    """A policy's success rate and mean return over a set of starts."""

    success_rate: float
    mean_return: float
    starts: int


def score_policy(task: str, distribution: str, act: Policy, seeds: Sequence[int],
                 goal_conditioned: bool = False, dynamics: str = "nominal") -> Score:
    """Run ``act(obs) -> action`` once from each seeded start of ``task`` (of its
    goal-conditioned variant, whose observations are dicts, with ``goal_conditioned``) on
    the arm ``dynamics`` names (arm.dynamics)."""
    if not seeds:
        raise ConfigError("a policy needs at least one start to be scored on")
    env = make_env(task, distribution=distribution,
                   **({"goal_conditioned": True} if goal_conditioned else {}),
                   dynamics=dynamics)
    wins, returns = 0, []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        total, info = 0.0, {}
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            if terminated or truncated:
                break
        wins += bool(info.get("is_success", False))
        returns.append(total)
    env.close()
    return Score(wins / len(seeds), float(np.mean(returns)), len(seeds))


@dataclass(frozen=True)
class CheckpointResult:
    episode: int
    validation: Score
    test: Score


def choose_checkpoint(results: Sequence[CheckpointResult]) -> CheckpointResult:
    """The validation set's choice: highest success, then highest return, then earliest."""
    return max(results, key=lambda r: (r.validation.success_rate, r.validation.mean_return,
                                       -r.episode))


@dataclass(frozen=True)
class Stability:
    """Of the checkpoints after the first with test success >= 80%, how many also reach it."""

    first_success: int | None  # that checkpoint's episode
    after: int  # checkpoints after it
    holding: int  # of those, with test success >= 80%

    @property
    def share(self) -> float | None:
        return self.holding / self.after if self.after else None


def stability(results: Sequence[CheckpointResult]) -> Stability:
    ordered = sorted(results, key=lambda r: r.episode)
    first = next((i for i, r in enumerate(ordered) if r.test.success_rate >= SOLVED_RATE), None)
    if first is None:
        return Stability(None, 0, 0)
    later = ordered[first + 1:]
    return Stability(ordered[first].episode, len(later),
                     sum(r.test.success_rate >= SOLVED_RATE for r in later))


def _run_config(run: Path) -> dict:
    meta_path = run / META
    if not run.is_dir() or not meta_path.is_file():
        raise ConfigError(f"{run} is not a training run directory (no {META})")
    try:
        cfg = json.loads(meta_path.read_text(encoding="utf-8"))["config"]
        task, backend, seed = cfg["task"], cfg["backend"], cfg["seed"]
        distribution = cfg.get("distribution", LEGACY_DISTRIBUTION)
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError,
            AttributeError) as err:
        raise ConfigError(f"{meta_path} is damaged ({type(err).__name__}: {err})") from None
    cfg = {**saved_config(cfg), "distribution": distribution}
    if task not in TASK_NAMES or backend not in BACKENDS or not isinstance(seed, int) or \
            distribution not in DISTRIBUTION_NAMES or cfg["dynamics"] not in TRAIN_DYNAMICS:
        raise ConfigError(f"{meta_path} is damaged (task {task!r}, backend {backend!r}, seed "
                          f"{seed!r}, distribution {distribution!r}, dynamics "
                          f"{cfg['dynamics']!r})")
    return cfg


def evaluation_name(summary: dict) -> str:
    """``evaluation.json``, or ``evaluation-DYNAMICS.json`` for a test on an arm other
    than the one the run trained on."""
    tested = summary["test_dynamics"]
    return EVALUATION if tested == summary["dynamics"] else f"evaluation-{tested}.json"


def write_evaluation(run_dir: str | Path, summary: dict) -> Path:
    """The run's evaluation file (:func:`evaluation_name`), written atomically."""
    return atomic_write_text(Path(run_dir) / evaluation_name(summary),
                             json.dumps(summary, indent=2) + "\n")


def evaluate_run(run_dir: str | Path, validation_starts: int = VALIDATION_STARTS,
                 test_starts: int = TEST_STARTS, write: bool = True,
                 dynamics: str | None = None) -> dict:
    """Every checkpoint of a run on the validation and the test set; the protocol's summary
    (with ``write``, also the run's evaluation file). The validation starts (which choose
    the checkpoint) run on the arm the run trained on; the test starts on ``dynamics``
    (arm.dynamics: ``nominal``, ``randomized`` or the held-out ``real-proxy``; default the
    training arm). Every checkpoint is loaded and checked before any is evaluated."""
    if dynamics is not None and dynamics not in DYNAMICS_NAMES:
        raise ConfigError(f"unknown dynamics {dynamics!r}; choose one of: "
                          f"{', '.join(DYNAMICS_NAMES)}")
    run = Path(run_dir)
    val_seeds = seed_set("validation", validation_starts)
    tst_seeds = seed_set("test", test_starts)
    cfg = _run_config(run)
    trained = cfg["dynamics"]
    tested = dynamics or trained
    paths = run_checkpoints(run)
    if not paths:
        raise ConfigError(f"{run} has no checkpoints yet (checkpoints/epNNNNN.npz)")
    checkpoints = [load_checkpoint(p) for p in paths]
    for ckpt in checkpoints:
        if ckpt.task != cfg["task"]:
            raise ConfigError(f"{ckpt.path} is a task {ckpt.task} checkpoint, but {run / META} "
                              f"says the run trains task {cfg['task']}")
    metrics = read_metrics(run)
    wall = {m["episode"] + 1: m["wall_s"] for m in metrics}
    results = []
    with single_threaded():
        for ckpt in checkpoints:
            act = policy_for(cfg["backend"], ckpt.spec, ckpt.actor)
            results.append(CheckpointResult(
                ckpt.episode,
                score_policy(cfg["task"], cfg["distribution"], act, val_seeds,
                             dynamics=trained),
                score_policy(cfg["task"], cfg["distribution"], act, tst_seeds,
                             dynamics=tested)))
        environment = environment_record()
    chosen = choose_checkpoint(results)
    final = max(results, key=lambda r: r.episode)
    stable = stability(results)
    best = max(r.validation.success_rate for r in results)
    summary = {
        "run": run.name, "task": cfg["task"], "distribution": cfg["distribution"],
        "dynamics": trained, "test_dynamics": tested,
        "backend": cfg["backend"], "seed": cfg["seed"],
        "solved": chosen.test.success_rate >= SOLVED_RATE,
        "chosen_checkpoint": chosen.episode,
        "chosen_validation_success": chosen.validation.success_rate,
        "chosen_test_success": chosen.test.success_rate,
        "wall_s_to_chosen": wall.get(chosen.episode),
        "final_checkpoint": final.episode,
        "final_test_success": final.test.success_rate,
        "first_test_success_checkpoint": stable.first_success,
        "stability": stable.share, "stability_holding": stable.holding,
        "stability_after": stable.after,
        "best_validation_success": best,  # the paper's figure (chosen and scored alike)
        "episodes_trained": len(metrics),
        "wall_s_total": metrics[-1]["wall_s"] if metrics else None,
        "validation_seeds": [val_seeds.start, val_seeds.stop],
        "test_seeds": [tst_seeds.start, tst_seeds.stop],
        "solved_rate": SOLVED_RATE,
        "checkpoints": [{"episode": r.episode, "validation": asdict(r.validation),
                         "test": asdict(r.test)} for r in results],
        "environment": environment,
    }
    if write:
        write_evaluation(run, summary)
    return summary


def _where(s: dict) -> str:
    """The start distribution, and the arms trained and tested on when not both nominal."""
    trained, tested = s["dynamics"], s["test_dynamics"]
    if trained == tested == "nominal":
        return s["distribution"]
    return f"{s['distribution']}; trained {trained}, tested {tested}"


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.0%}"


def table(summaries: list[dict]) -> str:
    """One markdown row per run: the protocol's figures, then the paper's."""
    lines = [
        "| run | task | distribution | backend | seed | solved | chosen checkpoint (validation) "
        "| its test success | final test success | stability | wall-clock to chosen (s) "
        "| paper's figure: best validation success |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        stab = "-" if s["stability"] is None else \
            f"{s['stability']:.0%} ({s['stability_holding']}/{s['stability_after']})"
        wall = "-" if s["wall_s_to_chosen"] is None else f"{s['wall_s_to_chosen']:.0f}"
        lines.append(
            f"| {s['run']} | {s['task']} | {_where(s)} | {s['backend']} | {s['seed']} "
            f"| {'yes' if s['solved'] else 'no'} | ep {s['chosen_checkpoint']} "
            f"({_pct(s['chosen_validation_success'])}) | {_pct(s['chosen_test_success'])} "
            f"| {_pct(s['final_test_success'])} | {stab} | {wall} "
            f"| {_pct(s['best_validation_success'])} |"
        )
    n = summaries[0] if summaries else None
    if n is not None:
        v, t = n["validation_seeds"], n["test_seeds"]
        lines.append("")
        lines.append(f"validation: {v[1] - v[0]} starts (env seeds {v[0]}..{v[1] - 1}); test: "
                     f"{t[1] - t[0]} starts (seeds {t[0]}..{t[1] - 1}); solved = the chosen "
                     f"checkpoint's test success >= {SOLVED_RATE:.0%}; stability = share of "
                     "the checkpoints after the first >= 80% test success that stay >= 80%")
    return "\n".join(lines) + "\n"
