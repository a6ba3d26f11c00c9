"""The cycle model: exact cycle counts of a plan when neither stream side stalls.

It steps the same state machines the RTL has -- one sequencer per pass, issuing a
group per cycle while every pass it reads from has finished the sample, and a
done counter LATENCY cycles behind the last group -- so it predicts the measured
counts exactly rather than approximately.
"""

from __future__ import annotations

from dataclasses import dataclass

from .pipeline import OUTPUT_LATENCY
from .plan import Plan
from .stream import StreamLayout, chain_starts_early, stream_layout


@dataclass(frozen=True)
class CycleReport:
    compute: int  # minibatch and parameters loaded -> all outputs ready
    job: int  # first input beat -> last output beat, parameters streamed (the output
    # register slice's cycle included)
    job_reuse: int  # the same with the parameters already loaded
    ideal: float  # multiplications per job / multipliers instantiated
    layout: StreamLayout

    @property
    def ratio(self) -> float:
        return self.compute / self.ideal


def pass_schedule(plan: Plan) -> dict[str, list[int]]:
    """Cycle (from the first compute cycle) at which each pass finishes each sample. The
    sequencers start at cycle -1 when the chain starts in the minibatch's last beat
    (:func:`~generator.hw.stream.chain_starts_early`), else at 0."""
    batch = plan.spec.batch
    sample = {p.name: 0 for p in plan.passes}
    group = {p.name: 0 for p in plan.passes}
    done_at: dict[str, list[int]] = {p.name: [] for p in plan.passes}
    t = -1 if chain_starts_early(plan) else 0
    limit = 10 * batch * sum(p.groups + p.latency for p in plan.passes) + 100
    while t < limit:
        finished = {name: sum(1 for c in cs if c <= t) for name, cs in done_at.items()}
        if all(n == batch for n in finished.values()):
            return done_at
        for p in plan.passes:  # every sequencer decides on the cycle's registered state
            b = sample[p.name]
            if b < batch and all(finished[d] > b for d in p.deps):
                if group[p.name] == p.groups - 1:
                    group[p.name] = 0
                    sample[p.name] = b + 1
                    done_at[p.name].append(t + p.latency)
                else:
                    group[p.name] += 1
        t += 1
    raise AssertionError("the pass dependencies never resolve")  # a plan bug, not user input


def compute_cycles(plan: Plan) -> int:
    """Cycles spent in the compute state: until every pass has finished every sample."""
    return max(c for cs in pass_schedule(plan).values() for c in cs) + 1


def cycle_report(plan: Plan) -> CycleReport:
    lay = stream_layout(plan)
    compute = compute_cycles(plan)
    out = lay.status_beats + lay.result_beats + OUTPUT_LATENCY  # through the register slice
    job_reuse = lay.header_beats + lay.batch_beats + compute + out
    return CycleReport(
        compute=compute,
        job=job_reuse + lay.param_beats,
        job_reuse=job_reuse,
        ideal=plan.multiplications_per_job / plan.multipliers,
        layout=lay,
    )
