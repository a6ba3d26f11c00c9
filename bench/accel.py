"""The accelerator: cycles measured by the cocotb cosimulation of the generated RTL.

The design is generated into ``build/bench/<name>`` and built once per simulator (the build
is cached there and reused while the RTL is unchanged, ``cosim/sim.py``). One request
streams a realistic job with its parameters, then the same job reusing them; the results
are compared word for word with the golden model, and the cycle counts the RTL reports
(compute: status word; job: first input beat -> last output beat, measured by the
testbench's monitor) are what the projection converts to time. A second, longer request
(``extra`` more jobs) gives the simulator's throughput as the marginal simulated cycles
per wall-clock second (the difference of the two requests, so the simulator's start-up
is not counted; the start-up is reported on its own).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from cosim.driver import run_jobs
from cosim.sim import build
from generator.contract.golden import golden
from generator.contract.random_jobs import make_job
from generator.contract.spec import DesignSpec
from generator.emit.verilog import write_design
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate
from generator.hw.devices import DEVICES, FAMILIES
from generator.hw.plan import Plan

# The host link of the paper's platform (Maxeler MAX4: a Stratix-V on PCIe Gen2 x8).
# Gen2: 5 GT/s per lane with 8b/10b coding = 4.0 GB/s per direction for 8 lanes; the
# assumed effective rate after TLP/DLLP overhead is 80% of that (typical for 128-256 B
# payloads). Per-transfer latency (DMA setup, interrupts) is NOT modelled.
PCIE_NAME = "PCIe Gen2 x8"
PCIE_RAW_BPS = 5e9 * 8 * 8 / 10 / 8  # bytes/s per direction: 4.0 GB/s
PCIE_EFFICIENCY = 0.8
PCIE_BPS = PCIE_RAW_BPS * PCIE_EFFICIENCY  # 3.2 GB/s
PCIE_NOTE = ("PCIe Gen2 x8: 5 GT/s x 8 lanes, 8b/10b -> 4.0 GB/s per direction; 80% "
             "effective after packet overhead (assumed) = 3.2 GB/s; latency not modelled")

# The paper's Stratix-V (Table II), from the generator's device and DSP-cost tables: 1963
# variable-precision blocks of two 18x18 multipliers = 3926 18x18 multipliers; a 32x32
# product takes four.
STRATIX_V = DEVICES["stratix-v-5sgsd8"]
_PER_18X18 = FAMILIES[STRATIX_V.family].per_multiplier(18)  # DSP blocks of one 18x18 multiply
STRATIX_V_18X18 = round(STRATIX_V.dsp / _PER_18X18)  # 3926
PRODUCTS_PER_32X32 = round(FAMILIES[STRATIX_V.family].per_multiplier(32) / _PER_18X18)  # 4
STRATIX_V_32X32 = STRATIX_V_18X18 // PRODUCTS_PER_32X32  # 981


def design(spec: DesignSpec, root: Path) -> tuple[Plan, Path]:
    elaborated = elaborate(spec)
    out = root / spec.name
    write_design(elaborated, out)
    return elaborated.plan, out


def link_bytes(plan: Plan, reuse: bool = False) -> tuple[int, int]:
    """Payload bytes host -> FPGA and FPGA -> host of one job (32-bit words, no padding)."""
    words_in = 1 + (0 if reuse else plan.param_words) + plan.batch_words
    words_out = 2 + plan.result_words
    return 4 * words_in, 4 * words_out


def cosim_measure(spec: DesignSpec, sim: str, root: Path, extra: int) -> dict[str, Any]:
    """Build ``spec``'s RTL for ``sim`` and measure cycles and simulator throughput."""
    plan, out = design(spec, root)
    t = time.perf_counter()
    b = build(out, sim)
    build_s = time.perf_counter() - t
    job = make_job(spec, seed=1)
    expected = golden(spec, job)

    t = time.perf_counter()
    first, again = run_jobs(b, plan, [(job, False), (job, True)])
    small_s = time.perf_counter() - t
    small_cycles = first.job_cycles + again.job_cycles
    exact = all(
        r.result.outputs is not None
        and all(np.array_equal(r.result.outputs[k], v) for k, v in expected.items())
        for r in (first, again)
    )
    res: dict[str, Any] = {
        "sim": sim, "config": spec.name, "stream_bits": spec.hardware.stream_bits,
        "clock_mhz": spec.hardware.clock_mhz, "k": spec.hardware.k,
        "compute_cycles": first.result.compute_cycles, "job_cycles": first.job_cycles,
        "job_reuse_cycles": again.job_cycles, "bit_exact": bool(exact),
        "build_s": build_s, "request_s": small_s, "request_cycles": small_cycles,
    }
    rep = cycle_report(plan)
    res["model"] = {"compute": rep.compute, "job": rep.job, "job_reuse": rep.job_reuse,
                    "ideal": rep.ideal}
    res["multipliers"] = plan.multipliers
    res["multiplications_per_job"] = plan.multiplications_per_job
    if extra > 0:
        t = time.perf_counter()
        runs = run_jobs(b, plan, [(job, False), (job, True)] + [(job, False)] * extra)
        big_s = time.perf_counter() - t
        big_cycles = sum(r.job_cycles for r in runs)
        res.update(big_request_s=big_s, big_request_cycles=big_cycles)
        if big_s > small_s:
            res["cycles_per_s"] = (big_cycles - small_cycles) / (big_s - small_s)
        res["startup_s"] = max(0.0, small_s - small_cycles / res.get("cycles_per_s", np.inf))
    res["cycles_per_s_incl_startup"] = small_cycles / small_s
    return res


def partial_throughput(spec: DesignSpec, sim: str, root: Path,
                       budgets: tuple[int, int] = (768, 1536)) -> dict[str, Any]:
    """Simulator throughput on a design too slow to finish a job in a benchmark (Icarus on
    the paper design): the testbench gives up after ``cycle_budget`` cycles without an
    output frame (and the cocotb test fails, which is expected here), so two requests with
    different budgets simulate a known number of cycles more; their time difference gives
    the marginal cycles per second without the start-up."""
    from cosim.sim import play
    from generator.hw.stream import encode_job

    plan, out = design(spec, root)
    t = time.perf_counter()
    b = build(out, sim)
    build_s = time.perf_counter() - t
    words = encode_job(plan, make_job(spec, seed=1), False)
    times = []
    for budget in budgets:
        request = {"phases": [{"jobs": [words]}], "stall": None, "cycle_budget": budget}
        t = time.perf_counter()
        try:
            play(b, request)
        except RuntimeError:
            pass  # "no output frame after N cycles": the budget ran out, as intended
        times.append(time.perf_counter() - t)
    # the testbench polls in steps of 64 cycles: it gives up after ceil(budget / 64) * 64
    cycles = [-(-budget // 64) * 64 for budget in budgets]
    rate = (cycles[1] - cycles[0]) / (times[1] - times[0]) if times[1] > times[0] else None
    return {"sim": sim, "config": spec.name, "stream_bits": spec.hardware.stream_bits,
            "build_s": build_s, "budgets": list(budgets), "times_s": times,
            "cycles_per_s": rate, "partial": True}
