"""A grid of training runs executed as Ray tasks (``python -m ddpg sweep``).

Every run of the grid (tasks x seeds x backends x design configs x the values of ``--grid``
settings, with ``--set`` overrides for all) is an ordinary ``ddpg train`` run directory in
the sweep directory, followed by its evaluation (``ddpg evaluate``'s ``evaluation.json``), so
any run can be inspected, resumed or re-evaluated on its own. Each run is one Ray task
using one CPU: ``ray.init()`` on this machine's cores by default, or an existing cluster with
``address`` (its workers need this project installed and the sweep directory on a shared
file system). A re-issued sweep skips the runs that are finished and evaluated and resumes
the others (``ddpg train``'s bit-exact resume); a run that fails is reported with its error
and does not stop the others.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text

from .evaluate import EVALUATION, TEST_STARTS, VALIDATION_STARTS, evaluate_run
from .train import META, TrainConfig, Trainer, saved_config

SWEEP = "sweep.json"  # the grid and its runs, in the sweep directory
STATUS = "status.json"  # each run's outcome as the last sweep saw it
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.=+-]*$")


@dataclass(frozen=True)
class Grid:
    """What a sweep runs: the product of its axes, each run a :class:`TrainConfig`."""

    tasks: tuple[str, ...]
    seeds: tuple[int, ...]
    backends: tuple[str, ...] = ("fixed",)
    designs: tuple[str, ...] = (TrainConfig.design,)
    # settings swept over: (name, values), each value a run of its own (the product)
    axes: tuple[tuple[str, tuple[object, ...]], ...] = ()
    # settings of every run
    fixed: dict[str, object] = field(default_factory=dict)
    validation: int = VALIDATION_STARTS
    test: int = TEST_STARTS


@dataclass(frozen=True)
class Run:
    name: str
    config: TrainConfig
    design_text: str

    def directory(self, sweep_dir: Path) -> Path:
        return sweep_dir / self.name


def _token(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return "none" if value is None else f"{value}"


def _design_name(path: str) -> str:
    stem = Path(path).stem
    if not _NAME.match(stem):
        raise ConfigError(f"design config {path!r}: its name {stem!r} makes no run directory "
                          "name (letters, digits and _ . = + - only)")
    return stem


def expand(grid: Grid) -> list[Run]:
    """Every run of the grid, named ``TASK-BACKEND[-DESIGN][-NAME=VALUE...]-sSEED``; each
    config is validated (the first bad one is a ConfigError) and each design read once."""
    for name, what in ((grid.tasks, "tasks"), (grid.seeds, "seeds"),
                       (grid.backends, "backends"), (grid.designs, "designs")):
        if not name:
            raise ConfigError(f"a sweep needs at least one of its {what}")
    known = {f.name for f in fields(TrainConfig)}
    own = {"task", "seed", "backend", "design"}
    for name, values in grid.axes:
        if name not in known or name in own:
            raise ConfigError(f"--grid {name}: not a setting to sweep over; one of: "
                              f"{', '.join(sorted(known - own))}")
        if not values:
            raise ConfigError(f"--grid {name}: no values")
    clash = sorted(set(grid.fixed) & ({n for n, _ in grid.axes} | own))
    if clash:
        raise ConfigError(f"--set {clash[0]}: the sweep's axes set it (use its option)")
    texts: dict[str, str] = {}
    for design in grid.designs:
        try:
            texts[design] = Path(design).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise ConfigError(f"cannot read design config {design}: {err}") from None
    several = len(grid.designs) > 1
    names = [_design_name(d) for d in grid.designs]
    if several and len(set(names)) < len(names):
        raise ConfigError("two design configs of the sweep have the same file name")
    runs, seen = [], set()
    for (design, dname), values, task, backend, seed in itertools.product(
            zip(grid.designs, names, strict=True), itertools.product(*[v for _, v in grid.axes]),
            grid.tasks, grid.backends, grid.seeds):
        swept = dict(zip([n for n, _ in grid.axes], values, strict=True))
        cfg = TrainConfig(**{**grid.fixed, **swept, "task": task, "backend": backend,
                             "seed": seed, "design": design})
        cfg.validate()
        parts = [cfg.task, backend] + ([dname] if several else []) + \
            [f"{n}={_token(v)}" for n, v in swept.items()] + [f"s{seed}"]
        name = "-".join(parts)
        if not _NAME.match(name):
            raise ConfigError(f"run name {name!r}: a value makes no directory name "
                              "(letters, digits and _ . = + - only)")
        if name in seen:
            continue  # (a value given twice)
        seen.add(name)
        runs.append(Run(name, cfg, texts[design]))
    return runs


def finished(run: Run, sweep_dir: Path, grid: Grid) -> bool:
    """Trained to its episodes with this config and evaluated on the grid's starts."""
    d = run.directory(sweep_dir)
    try:
        meta = json.loads((d / META).read_text(encoding="utf-8"))
        evaluation = json.loads((d / EVALUATION).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    try:
        return (saved_config(meta["config"]) == asdict(run.config)
                and meta["result"]["episodes"] == run.config.episodes
                and evaluation["episodes_trained"] == run.config.episodes
                and evaluation["validation_seeds"][1] - evaluation["validation_seeds"][0]
                == grid.validation
                and evaluation["test_seeds"][1] - evaluation["test_seeds"][0] == grid.test)
    except (KeyError, TypeError, IndexError):
        return False


def run_one(name: str, config: dict, design_text: str, run_dir: str, validation: int,
            test: int) -> dict:
    """Train (or resume) one run and evaluate it: a Ray task's body, also callable as is."""
    t0 = time.perf_counter()
    try:
        trainer = Trainer(TrainConfig(**config), run_dir, design_text=design_text)
        trainer.train(progress=False)
        summary = evaluate_run(run_dir, validation_starts=validation, test_starts=test)
    except ConfigError as err:
        return {"name": name, "status": "failed", "error": str(err),
                "seconds": time.perf_counter() - t0}
    except Exception as err:  # noqa: BLE001 -- a run's failure is reported, the others go on
        return {"name": name, "status": "failed", "error": f"{type(err).__name__}: {err}",
                "traceback": traceback.format_exc(), "seconds": time.perf_counter() - t0}
    return {"name": name, "status": "done", "seconds": time.perf_counter() - t0,
            "solved": summary["solved"], "chosen_test_success": summary["chosen_test_success"],
            "parameter_sha256": trainer.parameter_hash()}


def _grid_record(grid: Grid, runs: Sequence[Run]) -> dict:
    return {"grid": {**asdict(grid), "axes": [[n, list(v)] for n, v in grid.axes]},
            "runs": [r.name for r in runs]}


def _eta(done_s: list[float], left: int, slots: int) -> str:
    if not done_s or not left:
        return "-"
    s = sorted(done_s)[len(done_s) // 2] * left / max(1, slots)
    return f"{s / 60:.0f} min" if s >= 90 else f"{s:.0f} s"


Report = Callable[[str], None]


def sweep(grid: Grid, sweep_dir: str | Path, address: str | None = None,
          cpus: int | None = None, report: Report = print) -> dict[str, dict]:
    """Run the grid's unfinished runs as Ray tasks; return each run's outcome by name
    (``done``, ``skipped`` or ``failed`` with its error) and write ``status.json``."""
    out = Path(sweep_dir)
    runs = expand(grid)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"cannot create the sweep directory {out}: {err}") from None
    atomic_write_text(out / SWEEP, json.dumps(_grid_record(grid, runs), indent=2) + "\n")
    status: dict[str, dict] = {r.name: {"name": r.name, "status": "skipped"}
                               for r in runs if finished(r, out, grid)}
    todo = [r for r in runs if r.name not in status]
    report(f"sweep {out}: {len(runs)} runs, {len(status)} finished before, {len(todo)} to run")
    if todo:
        status.update(_run_on_ray(todo, out, grid, address, cpus, report))
    atomic_write_text(out / STATUS, json.dumps([status[r.name] for r in runs], indent=2) + "\n")
    return status


def _run_on_ray(todo: Sequence[Run], out: Path, grid: Grid, address: str | None,
                cpus: int | None, report: Report) -> dict[str, dict]:
    try:
        import ray
    except ImportError:
        raise ConfigError("the sweep runs on Ray, which is not installed: "
                          "pip install 'pechain[sweep]' (make sweep installs it)") from None
    init = {"address": address} if address else {"num_cpus": cpus or os.cpu_count() or 1}
    ray.init(include_dashboard=False, log_to_driver=False, configure_logging=False, **init)
    try:
        slots = max(1, int(ray.cluster_resources().get("CPU", 1)))
        task = ray.remote(num_cpus=1, max_retries=0)(run_one)
        pending = {task.remote(r.name, asdict(r.config), r.design_text,
                               str(r.directory(out).resolve()), grid.validation,
                               grid.test): r.name for r in todo}
        results: dict[str, dict] = {}
        seconds: list[float] = []
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            name = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except Exception as err:  # noqa: BLE001 -- a worker that died: that run failed
                result = {"name": name, "status": "failed",
                          "error": f"{type(err).__name__}: {err}".splitlines()[0]}
            results[name] = result
            if result["status"] == "done":
                seconds.append(result["seconds"])
                what = (f"solved {result['solved']}, chosen test success "
                        f"{result['chosen_test_success']:.0%}, {result['seconds']:.0f} s")
            else:
                what = f"FAILED: {result['error']}"
            failed = sum(r["status"] == "failed" for r in results.values())
            report(f"[{len(results)}/{len(todo)} done, {min(slots, len(pending))} running, "
                   f"{failed} failed; ETA {_eta(seconds, len(pending), slots)}] {name}: {what}")
        return results
    finally:
        ray.shutdown()
