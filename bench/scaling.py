"""How the design grows: compute cycles, multipliers and golden-model time against the
hidden-layer width (both networks) and against K (the paper design).

Cycles and multipliers come from the plan and the cycle model (``generator/cycles.py``,
proved equal to the cosimulated RTL by ``tests/test_cosim.py`` on every config it runs);
the golden-model time is measured.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from generator.contract.golden import golden
from generator.contract.random_jobs import make_job
from generator.contract.spec import DesignSpec
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate

from .common import stats, time_per_call

HIDDEN = (32, 64, 108, 256, 512)
KS = (1, 2, 3, 4, 6, 9, 12, 18, 27, 36, 54, 108)


def _point(spec: DesignSpec) -> dict[str, Any]:
    plan = elaborate(spec).plan
    rep = cycle_report(plan)
    return {"compute_cycles": rep.compute, "multipliers": plan.multipliers,
            "multiplications_per_job": plan.multiplications_per_job,
            "ideal_cycles": rep.ideal, "ratio_to_ideal": rep.ratio,
            "job_cycles": rep.job, "job_reuse_cycles": rep.job_reuse}


def vs_hidden(spec: DesignSpec, hidden: tuple[int, ...], repeats: int, inner: int,
              torch_gradient=None) -> list[dict[str, Any]]:
    out = []
    for h in hidden:
        s = replace(spec, name=f"{spec.name}_h{h}", actor_hidden=(h,), critic_hidden=(h,))
        p = _point(s)
        job = make_job(s, seed=0)
        t = time_per_call(lambda s=s, job=job: golden(s, job), repeats, inner)
        p.update(hidden=h, k=s.hardware.k, golden_s=stats(t))
        if torch_gradient is not None:
            p["torch_gradient_s"] = stats(torch_gradient(s))
        out.append(p)
    return out


def vs_k(spec: DesignSpec, ks: tuple[int, ...]) -> list[dict[str, Any]]:
    out = []
    for k in ks:
        s = replace(spec, hardware=replace(spec.hardware, k=k, k_pass=()))
        p = _point(s)
        p["k"] = k
        out.append(p)
    return out
