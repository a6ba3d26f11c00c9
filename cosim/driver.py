"""Put jobs through a generated design: encode, simulate, decode, measure cycles."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.contract.errors import ConfigError
from generator.contract.golden import Job
from generator.contract.spec import build_spec
from generator.hw.plan import Plan, build_plan
from generator.hw.stream import JobResult, decode_result, encode_job

from .sim import Build, play


def load_design(design_dir: str | Path) -> Plan:
    """The plan of a generated design, rebuilt from its manifest's spec."""
    path = Path(design_dir) / "manifest.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(
            f"{design_dir} is not a generated design (no manifest.json); "
            "run 'python -m generator generate CONFIG --out DIR' first"
        ) from None
    except (OSError, ValueError) as err:
        raise ConfigError(f"cannot read {path}: {err}") from None
    d = doc["spec"]
    raw = {
        "name": d["name"],
        "network": {k: d[k] for k in ("state_size", "action_size", "batch")}
        | {"actor_hidden": d["actor_hidden"], "critic_hidden": d["critic_hidden"]},
        "numeric": d["numeric"],
        "hardware": d["hardware"],
    }
    return build_plan(build_spec(raw, source=str(path)))


@dataclass(frozen=True)
class JobRun:
    result: JobResult
    job_cycles: int  # first input beat -> last output beat, inclusive, as measured


def run_jobs(
    build: Build,
    plan: Plan,
    jobs: list[tuple[Job, bool]],
    stall: dict[str, Any] | None = None,
    waves_to: Path | None = None,
) -> list[JobRun]:
    """Stream ``(job, reuse_params)`` pairs back to back and collect one result each."""
    return run_phases(build, plan, [{"jobs": [encode_job(plan, j, r) for j, r in jobs]}],
                      stall, waves_to)


def run_phases(
    build: Build,
    plan: Plan,
    phases: list[dict[str, Any]],
    stall: dict[str, Any] | None = None,
    waves_to: Path | None = None,
) -> list[JobRun]:
    """Play raw phases (word lists, optional ``reset_after``); see ``cosim/tb_top.py``."""
    words = sum(len(w) for ph in phases for w in ph["jobs"])
    request = {
        "phases": phases,
        "stall": stall,
        # generous: every word twice over at one word a cycle, plus the compute
        "cycle_budget": 4 * (words + plan.result_words) + 50_000,
    }
    res = play(build, request, waves_to)
    runs = []
    for i, frame in enumerate(res["frames"]):
        cycles = res["out_ends"][i] - res["in_starts"][i] + 1
        runs.append(JobRun(decode_result(plan, frame), cycles))
    return runs
