"""Aggregate evaluated runs (a sweep directory) into a table and plots (``python -m ddpg report``).

Runs are grouped by task, backend, design config and the settings that differ from the
defaults (the *agent*); each group's seeds make one row: runs solved / seeds, the test
success of the validation-chosen checkpoint (mean, standard deviation, min-max), the final
policy's test success, stability (median over the runs that reached >= 80% on the test set)
and the median and interquartile range of the episodes and the wall-clock to the chosen
checkpoint. One plot per task shows each agent's test success per checkpoint, the median
over seeds with a band from the lowest to the highest. When the runs' design configs span
more than one number format, the report adds the precision section (:mod:`.precision`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from generator.contract.errors import ConfigError
from generator.contract.files import atomic_path, atomic_write_text

from . import precision
from .evaluate import EVALUATION
from .train import META, TrainConfig

REPORT = "report.md"
_OWN = {"task", "backend", "seed", "design", "episodes"}  # a row's own columns


@dataclass(frozen=True)
class Evaluated:
    run: str
    task: str
    backend: str
    design: str
    agent: str  # the settings that differ from the defaults ("defaults" when none)
    seed: int
    summary: dict
    design_toml: str  # the design config's text the run recorded


def _agent(config: dict) -> str:
    defaults = asdict(TrainConfig())
    known = {f.name for f in fields(TrainConfig)}
    diff = [f"{k}={config[k]}" for k in sorted(config)
            if k in known and k not in _OWN and config[k] != defaults.get(k)]
    return ", ".join(diff) or "defaults"


def collect(sweep_dir: str | Path) -> list[Evaluated]:
    """Every evaluated run directly inside ``sweep_dir`` (its ``evaluation.json`` and
    ``train.json``), in name order; runs not yet evaluated are left out."""
    root = Path(sweep_dir)
    if not root.is_dir():
        raise ConfigError(f"{root} is not a directory")
    out = []
    for d in sorted(p for p in root.iterdir() if (p / EVALUATION).is_file()):
        try:
            summary = json.loads((d / EVALUATION).read_text(encoding="utf-8"))
            meta = json.loads((d / META).read_text(encoding="utf-8"))
            config = meta["config"]
            out.append(Evaluated(d.name, config["task"], config["backend"],
                                 Path(config["design"]).stem, _agent(config),
                                 int(config["seed"]), summary, str(meta["design_toml"])))
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
            raise ConfigError(f"{d} is damaged ({type(err).__name__}: {err})") from None
    return out


def _median_iqr(values: Sequence[float]) -> str:
    if not values:
        return "-"
    q1, med, q3 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return f"{med:.0f} [{q1:.0f}-{q3:.0f}]"


def _spread(values: Sequence[float]) -> str:
    v = np.asarray(values, dtype=float)
    sd = f" ± {v.std(ddof=1):.0%}" if len(v) > 1 else ""
    return f"{v.mean():.0%}{sd} ({v.min():.0%}-{v.max():.0%})"


def groups(runs: Sequence[Evaluated]) -> dict[tuple[str, str, str, str], list[Evaluated]]:
    out: dict[tuple[str, str, str, str], list[Evaluated]] = {}
    for r in runs:
        out.setdefault((r.task, r.backend, r.design, r.agent), []).append(r)
    return {k: sorted(v, key=lambda r: r.seed) for k, v in sorted(out.items())}


def table(runs: Sequence[Evaluated]) -> str:
    head = ("| task | backend | design | agent | solved / seeds | test success of the chosen "
            "checkpoint: mean ± sd (min-max) | final test success (median) | stability "
            "(median) | episodes to chosen: median [IQR] | wall-clock to chosen (s): median "
            "[IQR] | seeds |\n|---|---|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for (task, backend, design, agent), rs in groups(runs).items():
        s = [r.summary for r in rs]
        stable = [x["stability"] for x in s if x.get("stability") is not None]
        walls = [x["wall_s_to_chosen"] for x in s if x.get("wall_s_to_chosen") is not None]
        rows.append(
            f"| {task} | {backend} | {design} | {agent} | {sum(x['solved'] for x in s)} / "
            f"{len(s)} | {_spread([x['chosen_test_success'] for x in s])} | "
            f"{np.median([x['final_test_success'] for x in s]):.0%} | "
            f"{f'{np.median(stable):.0%}' if stable else '-'} | "
            f"{_median_iqr([x['chosen_checkpoint'] for x in s])} | {_median_iqr(walls)} | "
            f"{', '.join(str(r.seed) for r in rs)} |")
    return head + "\n".join(rows) + "\n"


def plot_curves(runs: Sequence[Evaluated], out_dir: Path) -> list[Path]:
    """``curves-TASK.png``: each agent's test success per checkpoint over its seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    by_task: dict[str, dict[tuple[str, str, str], list[Evaluated]]] = {}
    for (task, backend, design, agent), rs in groups(runs).items():
        by_task.setdefault(task, {})[(backend, design, agent)] = rs
    for task, agents in by_task.items():
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for (backend, design, agent), rs in agents.items():
            curves = [{c["episode"]: c["test"]["success_rate"] for c in r.summary["checkpoints"]}
                      for r in rs]
            episodes = sorted(set.intersection(*(set(c) for c in curves)))
            if not episodes:
                continue
            y = np.array([[c[e] for e in episodes] for c in curves])
            label = f"{backend}, {design}, {agent} ({len(rs)} seeds)"
            line, = ax.plot(episodes, np.median(y, axis=0), label=label)
            ax.fill_between(episodes, y.min(axis=0), y.max(axis=0), color=line.get_color(),
                            alpha=0.2)
        ax.axhline(0.8, color="grey", lw=0.5, ls="--")
        ax.set_ylim(0, 1)
        ax.set_xlabel("episode")
        ax.set_ylabel("test success (median, min-max)")
        ax.set_title(f"task {task}")
        ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        path = out_dir / f"curves-{task}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=100, format="png")
        plt.close(fig)
        paths.append(path)
    return paths


def write_report(sweep_dir: str | Path, out: str | Path | None = None) -> tuple[Path, str]:
    """``report.md`` (or ``out``) and the plots beside it; the table's text."""
    runs = collect(sweep_dir)
    if not runs:
        raise ConfigError(f"{sweep_dir} holds no evaluated runs (RUN/{EVALUATION})")
    path = Path(out) if out else Path(sweep_dir) / REPORT
    plots = plot_curves(runs, path.parent)
    text = (f"# Sweep {Path(sweep_dir).name}: {len(runs)} evaluated runs\n\n" + table(runs) +
            "\nSolved: the validation-chosen checkpoint reaches >= 80% on the test starts "
            "(docs/training.md, *Evaluation*). Stability: the share of checkpoints after the "
            "first >= 80% test success that stay >= 80%, over the runs that reached it.\n\n" +
            "".join(f"![{p.stem}]({p.name})\n" for p in plots) +
            precision.section(runs, path.parent))
    atomic_write_text(path, text)
    return path, text
