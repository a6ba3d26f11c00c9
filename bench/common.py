"""What every benchmark row looks like, and how timings are repeated and summarised.

A row is one number with its unit, its *kind* and its conditions:

* ``measured``  -- timed or counted on this machine in this run (wall-clock timings are the
  median over repeats, with the spread in ``stats``);
* ``cosim``     -- counted by the cocotb cosimulation of the generated RTL (clock cycles,
  exact, no spread);
* ``projected`` -- derived from cosimulation-measured cycles at the config's clock, or from a
  stated bandwidth, i.e. what the hardware would take, not something that ran;
* ``model``     -- from the cycle model / plan (``generator/cycles.py``), which the cosimulation
  tests prove equal to the RTL for every config they run;
* ``ratio``     -- a quotient of two other rows (named in ``conditions``);
* ``skipped``   -- not measured in this run, with the reason in ``note``.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from typing import Any

KINDS = ("measured", "cosim", "projected", "model", "ratio", "skipped")


def stats(samples: list[float]) -> dict[str, float]:
    """Median, quartiles, min and max of repeated samples."""
    s = sorted(samples)
    if len(s) >= 2:
        q1, _, q3 = statistics.quantiles(s, n=4, method="inclusive")
    else:
        q1 = q3 = s[0]
    return {"median": statistics.median(s), "q1": q1, "q3": q3, "min": s[0], "max": s[-1],
            "n": len(s)}


def time_per_call(fn: Callable[[], Any], repeats: int, inner: int) -> list[float]:
    """Seconds per call: ``repeats`` samples, each the mean of ``inner`` back-to-back calls
    (after one warm-up call)."""
    fn()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(inner):
            fn()
        out.append((time.perf_counter() - t) / inner)
    return out


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process (from ``/proc``)."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def loadavg() -> float:
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return float("nan")


def row(section: str, name: str, value: float | None, unit: str, kind: str,
        conditions: dict[str, Any] | None = None, samples: list[float] | None = None,
        note: str = "") -> dict[str, Any]:
    """One result row; with ``samples`` the value is their median and ``stats`` their spread."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}")
    r: dict[str, Any] = {"section": section, "name": name, "unit": unit, "kind": kind,
                         "conditions": dict(conditions or {})}
    if samples is not None:
        r["stats"] = stats(samples)
        value = r["stats"]["median"]
    r["value"] = value
    if note:
        r["note"] = note
    return r


def skipped(section: str, name: str, unit: str, note: str,
            conditions: dict[str, Any] | None = None) -> dict[str, Any]:
    return row(section, name, None, unit, "skipped", conditions, note=note)


def interleaved(fns: dict[str, Callable[[], Any]], repeats: int, inner: int,
                before: dict[str, Callable[[], Any]] | None = None) -> dict[str, list[float]]:
    """Seconds per call of several functions, timed in turns: each of ``repeats`` rounds
    takes one sample (the mean of ``inner`` back-to-back calls) of every function, so on a
    machine whose load changes over minutes every function sees the same conditions and
    their ratios are fair. ``before[name]`` runs (untimed) before each of name's samples."""
    before = before or {}
    for name, fn in fns.items():
        if name in before:
            before[name]()
        fn()  # warm-up
    out: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            if name in before:
                before[name]()
            t = time.perf_counter()
            for _ in range(inner):
                fn()
            out[name].append((time.perf_counter() - t) / inner)
    return out
