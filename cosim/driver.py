"""Put jobs through a generated design: encode, simulate, decode, measure cycles."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.contract.layout import Job
from generator.hw.plan import Plan
from generator.hw.stream import JobResult, cycle_budget, decode_result, encode_job

from .sim import Build, play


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
        "cycle_budget": cycle_budget(plan, words),
    }
    res = play(build, request, waves_to)
    runs = []
    for i, frame in enumerate(res["frames"]):
        cycles = res["out_ends"][i] - res["in_starts"][i] + 1
        runs.append(JobRun(decode_result(plan, frame), cycles))
    return runs
