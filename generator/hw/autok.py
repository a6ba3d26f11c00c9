"""Parallelism chosen for a device: ``[hardware] k = "auto"`` with a DSP budget.

The cost of a design in DSP blocks is the plan's multiplier count (every multiplier is
one W x W product, ``fx_mul``) times the cost of one W x W multiply on the target's DSP
blocks. Each pass's multipliers grow linearly with its K, so for every pass the useful K
are the smallest ones giving each distinct ``ceil(L/K)`` (cycles per sample). The search:

1. the balanced design: the fewest cycles per sample G such that every pass at
   ``K = ceil(L/G)`` fits the budget (what the paper did, K = 6 everywhere);
2. then, greedily, the step of one pass to its next useful K that lowers the compute
   cycles of the cycle model (:mod:`generator.hw.cycles`, exact) most per DSP block, while
   the design still fits, until no step helps.

The result is written into the spec as explicit per-pass K (``k_pass``), so the plan,
the RTL, the cycle model and the manifest read it like any hand-written K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from generator.contract.errors import ConfigError
from generator.contract.spec import DesignSpec

from .cycles import compute_cycles
from .devices import DEFAULT_FAMILY, DEVICES, FAMILIES, check_device
from .plan import Plan, build_plan


@dataclass(frozen=True)
class Choice:
    k: dict[str, int]
    budget: int
    family: str
    device: str
    dsp: int
    compute: int
    ideal: float  # multiplications per job / multipliers the budget could hold
    balanced_groups: int


def with_k(spec: DesignSpec, ks: dict[str, int]) -> DesignSpec:
    """``spec`` with these per-pass K written out (the form every plan is built from)."""
    return replace(spec, hardware=replace(spec.hardware, k=max(ks.values()),
                                          k_pass=tuple(sorted(ks.items()))))


def _fixed_plan(spec: DesignSpec, ks: dict[str, int]) -> Plan:
    hw = replace(spec.hardware, k=max(ks.values()), k_pass=tuple(sorted(ks.items())),
                 k_auto=False, dsp_budget=0, device="")
    return build_plan(replace(spec, hardware=hw))


def choose_k(spec: DesignSpec) -> Choice:
    """Per-pass K minimising compute cycles within the spec's DSP budget."""
    hw = spec.hardware
    if hw.device:
        check_device(hw.device)
    dev = DEVICES.get(hw.device) if hw.device else None
    family = dev.family if dev else DEFAULT_FAMILY
    budget = hw.dsp_budget or (dev.dsp if dev else 0)
    fam = FAMILIES[family]
    per = fam.per_multiplier(spec.numeric.width)

    base = build_plan(replace(spec, hardware=replace(hw, k=1, k_pass=(), k_auto=False,
                                                     dsp_budget=0, device="")))
    lengths = {p.name: p.length for p in base.passes}
    fixed = {p.name: sum(v for g, v in p.multiplier_groups().items() if g.startswith("post"))
             for p in base.passes}
    slope = {p.name: p.multipliers - fixed[p.name] for p in base.passes}  # per unit of K

    def cost(ks: dict[str, int]) -> int:
        mults = sum(slope[n] * k + fixed[n] for n, k in ks.items())
        return math.ceil(mults * per - 1e-9)

    ones = dict.fromkeys(lengths, 1)
    if cost(ones) > budget:
        what = (f"'hardware.device' = '{dev.name}' ({budget} {fam.dsp_unit})"
                if dev and not hw.dsp_budget else
                f"'hardware.dsp_budget' = {budget} ({fam.dsp_unit} of {family})")
        raise ConfigError(
            f"{what} cannot hold even K = 1 in every pass: that "
            f"needs {cost(ones)} ({base.multipliers} multipliers x {per:g} per "
            f"{spec.numeric.width}x{spec.numeric.width} multiply on {family}); use a larger "
            "budget or device, or smaller networks")

    # 1. balanced: the fewest cycles per sample that fit
    longest = max(lengths.values())
    best_g = longest
    for g in range(longest, 0, -1):
        ks = {n: math.ceil(L / g) for n, L in lengths.items()}
        if cost(ks) <= budget:
            best_g = g
        else:
            break
    ks = {n: math.ceil(L / best_g) for n, L in lengths.items()}

    def cycles(kk: dict[str, int]) -> int:
        return compute_cycles(_fixed_plan(spec, kk))

    current = cycles(ks)
    # 2. greedy steps of single passes to their next useful K
    while True:
        best = None
        for n, L in lengths.items():
            g = math.ceil(L / ks[n])
            if g == 1:
                continue
            nk = math.ceil(L / (g - 1))
            trial = {**ks, n: nk}
            extra = cost(trial) - cost(ks)
            if cost(trial) > budget:
                continue
            c = cycles(trial)
            if c < current:
                gain = (current - c) / max(extra, 1)
                if best is None or gain > best[0]:
                    best = (gain, trial, c)
        if best is None:
            break
        _, ks, current = best
    held = budget / per  # multipliers the budget could hold
    return Choice(k=ks, budget=budget, family=family, device=dev.name if dev else "",
                  dsp=cost(ks), compute=current, ideal=base.multiplications_per_job / held,
                  balanced_groups=best_g)


def describe_choice(spec: DesignSpec, c: Choice | None) -> list[str]:
    """Lines for ``generate``'s output when K was chosen automatically."""
    if c is None:
        return []
    fam = FAMILIES[c.family]
    where = f"device {c.device}" if c.device else "budget"
    plan = _fixed_plan(spec, c.k)
    ks = ", ".join(f"{n}={k}" for n, k in c.k.items())
    return [
        f"auto K for {where}: {c.budget} {fam.dsp_unit} ({c.family}, "
        f"{fam.per_multiplier(spec.numeric.width):g} per {spec.numeric.width}x"
        f"{spec.numeric.width} multiply)",
        f"  chosen K: {ks}",
        f"  predicted: {plan.multipliers} multipliers = {c.dsp} {fam.dsp_unit} "
        f"({100 * c.dsp / c.budget:.1f}% of {c.budget}); compute {c.compute} cycles; "
        f"multiplier-bound ideal for the budget {c.ideal:.1f} cycles",
    ]


def choice_record(spec: DesignSpec, c: Choice | None) -> dict[str, object] | None:
    """The manifest's ``auto_k`` entry (None unless k = "auto")."""
    if c is None:
        return None
    return {"k": c.k, "budget": c.budget, "family": c.family, "device": c.device,
            "dsp_unit": FAMILIES[c.family].dsp_unit, "dsp": c.dsp,
            "per_multiplier": FAMILIES[c.family].per_multiplier(spec.numeric.width),
            "compute_cycles": c.compute, "ideal_compute_for_budget": round(c.ideal, 3),
            "balanced_cycles_per_sample": c.balanced_groups,
            "device_source": DEVICES[c.device].source if c.device else "",
            "cost_source": FAMILIES[c.family].source}
