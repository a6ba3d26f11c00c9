"""Time per minibatch of the golden model (bit-exact) and the float reference.

A benchmark, not a test: prints the median and spread of repeated timings of one
gradient job on realistic data. Usage: ``python bench/bench_golden.py [--config C]``.
"""

from __future__ import annotations

import argparse
import statistics

from bench.common import time_per_call
from generator.contract.golden import golden, reference
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/paper.toml")
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--inner", type=int, default=50)
    args = parser.parse_args()
    spec = load_spec(args.config)
    job = make_job(spec, seed=0)
    print(f"design '{spec.name}': actor {spec.actor_sizes}, critic {spec.critic_sizes}, "
          f"batch {spec.batch}, {spec.numeric.describe()}")
    for label, fn in (
        ("golden (fixed, int64)", lambda: golden(spec, job)),
        ("reference (float64, pwl tanh)", lambda: reference(spec, job, tanh="pwl")),
    ):
        t = time_per_call(fn, args.repeats, args.inner)
        q1, _, q3 = statistics.quantiles(t, n=4)
        print(f"  {label:<32} median {statistics.median(t) * 1e3:7.3f} ms/minibatch "
              f"(IQR {q1 * 1e3:.3f}-{q3 * 1e3:.3f}, {args.repeats}x{args.inner} calls)")


if __name__ == "__main__":
    main()
