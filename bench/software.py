"""This project's software paths, timed per minibatch / per update on this machine.

* the gradient job alone: the golden model (bit-exact Q format, int64 numpy) and the float
  reference (float64, piecewise-linear tanh), as in ``bench/bench_golden.py``;
* a full DDPG update (``ddpg.agent.DDPG.update``: TD targets, the job, Adam, soft updates)
  with the ``fixed`` and ``float`` backends, and with the ``rtl`` backend (the generated
  RTL in a Verilator harness) when ``ddpg.backends`` has it;
* the host's share of a ``fixed``/FPGA update: everything ``DDPG.update`` does except the
  gradient job (TD targets from the golden forward pass, quantising the snapshot,
  dequantising the gradients, two Adam steps, soft target updates), timed with a backend
  whose job returns precomputed results; plus the stream encoder (``encode_job``);
* ``python -m generator generate`` (what ``make generate`` runs), wall time of the process.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ddpg.agent import DDPG, AgentConfig
from ddpg.backends import BACKENDS, FixedBackend, make_backend
from ddpg.replay import Batch
from generator.contract.golden import golden, reference
from generator.contract.layout import Job
from generator.contract.random_jobs import make_job
from generator.contract.spec import DesignSpec
from generator.hw.design import elaborate
from generator.hw.stream import encode_job

from .common import cpu_seconds
from .workload import arm_buffer, time_updates


def random_batch(spec: DesignSpec, rng: np.random.Generator) -> Batch:
    b, s, a = spec.batch, spec.state_size, spec.action_size
    return Batch(np.clip(rng.normal(0, 1, (b, s)), -4, 4), rng.uniform(-1, 1, (b, a)),
                 rng.normal(-1, 1, b), np.clip(rng.normal(0, 1, (b, s)), -4, 4),
                 (rng.random(b) < 0.05).astype(float))


def callables(spec: DesignSpec) -> dict[str, Any]:
    """Zero-argument functions for interleaved timing: the two kernels, the full update with
    the fixed and float backends, the host's share around a job, the stream encoder."""
    job = make_job(spec, seed=0)
    plan = elaborate(spec).plan
    out: dict[str, Any] = {
        "golden": lambda: golden(spec, job),
        "float_reference": lambda: reference(spec, job, tanh="pwl"),
    }
    for name, backend in (("update_fixed", FixedBackend(spec)),
                          ("update_float", make_backend("float", spec)),
                          ("host_update", _PrecomputedJob(spec))):
        rng = np.random.default_rng(0)
        agent = DDPG(spec, backend, AgentConfig(), rng)
        batches = [random_batch(spec, rng) for _ in range(16)]
        counter = iter(range(10**12))
        out[name] = (lambda agent=agent, batches=batches, counter=counter:
                     agent.update(batches[next(counter) % 16]))
    out["encode_job"] = lambda: encode_job(plan, job, False)
    return out


class _PrecomputedJob(FixedBackend):
    """The fixed backend with the gradient job replaced by a lookup: what is left of
    ``DDPG.update`` is the host's work around an accelerator job."""

    def __init__(self, spec: DesignSpec) -> None:
        super().__init__(spec)
        self._out: dict[str, np.ndarray] | None = None

    def run_job(self, job: Job) -> dict[str, np.ndarray]:
        if self._out is None:
            self._out = golden(self.spec, job)
        return self._out


def rtl_backend_times(spec: DesignSpec, updates: int, repeats: int) -> dict[str, Any] | None:
    """Updates/s of the ``rtl`` backend on arm transitions, and its Verilator harness's
    cycles/s, measured as ``bench/bench_rtl_backend.py`` measures them (:mod:`bench.workload`);
    None when ``ddpg.backends`` has no ``rtl`` backend."""
    if "rtl" not in BACKENDS:
        return None
    t = time.perf_counter()
    backend = make_backend("rtl", spec)
    harness = backend.harness
    open_s = time.perf_counter() - t
    out: dict[str, Any] = {"open_s": open_s, "updates": updates, "repeats": repeats,
                           "via": "bench/workload.py"}
    try:
        buf = arm_buffer(spec, 2000)
        out["updates_per_s"] = time_updates(spec, backend, buf, updates, repeats)
        job = make_job(spec, seed=0)
        words = np.asarray(encode_job(harness.plan, job), dtype=np.uint32)
        _, cycles = harness.run_job(job)
        walls, cpus = [], []
        for _ in range(repeats):
            c0, t0 = cpu_seconds(harness.proc.pid), time.perf_counter()
            for _ in range(updates):
                harness.run(words)
            walls.append(time.perf_counter() - t0)
            cpus.append(cpu_seconds(harness.proc.pid) - c0)
        out["harness_cycles_per_s_wall"] = [updates * cycles / w for w in walls]
        out["harness_cycles_per_s_cpu"] = [updates * cycles / max(c, 1e-9) for c in cpus]
        out["job_cycles"] = cycles
    finally:
        harness.close()
    return out


def generate_times(config: str, repeats: int) -> list[float]:
    """Wall time of ``python -m generator generate CONFIG --out TMP`` (a fresh process)."""
    out = []
    with tempfile.TemporaryDirectory(prefix="pechain-bench-gen-") as tmp:
        for i in range(repeats):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "generator", "generate", config, "--out",
                            str(Path(tmp) / str(i))], check=True, capture_output=True)
            out.append(time.perf_counter() - t)
    return out
