"""Updates per second of the ``rtl`` training backend, and Verilator cycles per second.

A benchmark, not a test. For each stream width it generates the design (the config,
or the config with another ``stream_bits``), builds its streaming Verilator harness
(cached under build/rtl/), fills a replay buffer from the arm, then times full DDPG
updates (TD targets, quantised snapshot, the job through the RTL, Adam, soft updates)
and reports the median over repeats. It also times the harness alone on the same job
(job words streamed back to back) and reads the harness process's CPU time from
/proc, so the cycles/s figure is the simulator's own, whatever else the machine runs.

    python bench/bench_rtl_backend.py [--config configs/paper.toml] [--widths 32,512]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from bench.common import cpu_seconds
from bench.workload import arm_buffer, time_updates, with_width
from cosim.harness import open_harness
from ddpg.backends import FixedBackend, RtlBackend
from ddpg.replay import ReplayBuffer
from generator.contract.golden import golden
from generator.contract.random_jobs import make_job
from generator.contract.spec import DesignSpec, load_spec
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate
from generator.hw.stream import encode_job


def bench_width(spec: DesignSpec, buf: ReplayBuffer, args: argparse.Namespace) -> None:
    rep = cycle_report(elaborate(spec).plan)
    print(f"\n{spec.hardware.stream_bits}-bit stream ({spec.hardware.stream_words} words/beat), "
          f"K={spec.hardware.k}: {rep.job} cycles/job (model), compute {rep.compute}")
    start = time.perf_counter()
    harness = open_harness(spec)
    print(f"  harness ready in {time.perf_counter() - start:.1f} s (build cached under build/rtl/)")
    job = make_job(spec, seed=0)
    result, cycles = harness.run_job(job)
    expected = golden(spec, job)
    same = result.outputs is not None and all(
        np.array_equal(result.outputs[k], v) for k, v in expected.items())
    print(f"  one job: {cycles} cycles measured, outputs {'= golden' if same else 'MISMATCH'}")

    # the harness alone: the same words streamed back to back
    words = np.asarray(encode_job(harness.plan, job), dtype=np.uint32)
    walls, cpus = [], []
    for _ in range(args.repeats):
        c0, t0 = cpu_seconds(harness.proc.pid), time.perf_counter()
        for _ in range(args.jobs):
            harness.run(words)
        walls.append(time.perf_counter() - t0)
        cpus.append(cpu_seconds(harness.proc.pid) - c0)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    sim = args.jobs * cycles
    print(f"  harness alone, {args.repeats}x{args.jobs} jobs: {wall / args.jobs * 1e3:.2f} ms/job "
          f"wall = {sim / wall:,.0f} cycles/s; harness CPU {cpu / args.jobs * 1e3:.2f} ms/job "
          f"= {sim / max(cpu, 1e-9):,.0f} cycles/s")

    rates = time_updates(spec, RtlBackend(spec, harness), buf, args.updates, args.repeats)
    print(f"  rtl backend, DDPG updates: median {statistics.median(rates):.1f} updates/s "
          f"(min {min(rates):.1f}, max {max(rates):.1f}; {args.repeats}x{args.updates})")
    harness.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/paper.toml")
    parser.add_argument("--widths", default="32,512", help="stream widths in bits")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--updates", type=int, default=40, help="updates per repeat")
    parser.add_argument("--jobs", type=int, default=40, help="harness-only jobs per repeat")
    args = parser.parse_args()
    spec = load_spec(args.config)
    print(f"design '{spec.name}': actor {spec.actor_sizes}, critic {spec.critic_sizes}, "
          f"batch {spec.batch}, {spec.numeric.describe()}; {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}")
    buf = arm_buffer(spec, 2000)
    rates = time_updates(spec, FixedBackend(spec), buf, args.updates, args.repeats)
    print(f"fixed backend (golden model), for reference: median "
          f"{statistics.median(rates):.1f} updates/s")
    for bits in (int(w) for w in args.widths.split(",")):
        bench_width(with_width(spec, bits), buf, args)


if __name__ == "__main__":
    main()
