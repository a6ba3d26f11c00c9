"""Whole-kernel cosimulation: the RTL against the golden model, word for word, and the
measured cycle counts against the cycle model.

Each design is generated and built once per session (``build/cosim/<config>``, reused
while its RTL is unchanged); each test plays one request of several jobs through it.
"""

from __future__ import annotations

import dataclasses
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_cli_error, require_iverilog, run_python

from cosim.driver import run_jobs, run_phases
from cosim.sim import build
from generator.contract.golden import golden
from generator.contract.layout import Job
from generator.contract.npzio import load_outputs
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec
from generator.emit.verilog import write_design
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate
from generator.hw.plan import Plan, build_plan
from generator.hw.stream import (
    STATUS_BAD_HEADER,
    STATUS_LONG,
    STATUS_NO_PARAMS,
    STATUS_OK,
    STATUS_SHORT,
    encode_job,
)

pytestmark = [pytest.mark.hardware, pytest.mark.rtl]

ROOT = Path("build/cosim")
ALL = ["tiny", "two_hidden", "odd", "q6_10", "nearest",
       pytest.param("paper", marks=[pytest.mark.slow, pytest.mark.extended]),
       pytest.param("paper_wide", marks=[pytest.mark.slow, pytest.mark.extended])]
SMALL = ["tiny", "two_hidden", "odd", "q6_10", "nearest"]


def _spec(config: str):
    """A config file; "paper_wide": the paper design with a 512-bit stream; "tiny_wide": the
    tiny design with K = 4 (the critic's W0 rows in one group) and a 512-bit stream, so the
    last parameter beat carries words of a weight bank that the first group reads."""
    if config == "tiny_wide":
        tiny = load_spec("configs/tiny.toml")
        hw = dataclasses.replace(tiny.hardware, stream_bits=512, k=4)
        return dataclasses.replace(tiny, name="tiny_wide", hardware=hw)
    if config == "paper_wide":
        paper = load_spec("configs/paper.toml")
        hw = dataclasses.replace(paper.hardware, stream_bits=512)
        return dataclasses.replace(paper, name="paper_wide", hardware=hw)
    return load_spec(f"configs/{config}.toml")


@cache
def _design(config: str) -> tuple[Plan, Path]:
    design = elaborate(_spec(config))
    out = ROOT / config
    write_design(design, out)
    return design.plan, out


def _build(config: str, sim: str = "verilator"):
    plan, out = _design(config)
    if sim == "icarus":
        require_iverilog()
    return plan, build(out, sim)


def _with_batch(params: Job, batch: Job) -> Job:
    return Job(params.actor, params.critic, batch.s, batch.a, batch.y)


def _check(plan: Plan, job: Job, run, reuse: bool, stalled: bool = False) -> None:
    expected = golden(plan.spec, job)
    assert run.result.status == STATUS_OK
    for key, want in expected.items():
        np.testing.assert_array_equal(run.result.outputs[key], want, err_msg=key)
    rep = cycle_report(plan)
    assert run.result.compute_cycles == rep.compute  # stalls never reach the compute phase
    if not stalled:
        assert run.job_cycles == (rep.job_reuse if reuse else rep.job)


def _standard_jobs(plan: Plan, seed: int) -> list[tuple[Job, bool, Job]]:
    """(sent job, reuse flag, the job the hardware computes) for three back-to-back jobs."""
    spec = plan.spec
    first = make_job(spec, seed)
    wild = make_job(spec, seed + 1, full_range=True)
    second_batch = make_job(spec, seed + 2)
    return [(first, False, first), (wild, False, wild),
            (second_batch, True, _with_batch(wild, second_batch))]


@pytest.mark.parametrize("config", ALL)
def test_bit_exact_and_cycle_exact(config):
    plan, b = _build(config)
    jobs = _standard_jobs(plan, seed=100)
    runs = run_jobs(b, plan, [(sent, reuse) for sent, reuse, _ in jobs])
    assert len(runs) == len(jobs)
    for (_, reuse, computed), run in zip(jobs, runs, strict=True):
        _check(plan, computed, run, reuse)


@pytest.mark.parametrize("config", SMALL)
def test_random_stalls_change_nothing(config):
    plan, b = _build(config)
    jobs = _standard_jobs(plan, seed=200)
    stall = {"seed": 7, "probability": 0.35}
    runs = run_jobs(b, plan, [(sent, reuse) for sent, reuse, _ in jobs], stall=stall)
    rep = cycle_report(plan)
    for (_, reuse, computed), run in zip(jobs, runs, strict=True):
        _check(plan, computed, run, reuse, stalled=True)
        assert run.job_cycles > (rep.job_reuse if reuse else rep.job)  # it did stall


@pytest.mark.parametrize("config", ["tiny", "nearest"])
def test_protocol_errors_are_reported_and_recovered(config):
    plan, b = _build(config)
    p = plan.spec.hardware.stream_words
    job = make_job(plan.spec, 300)
    full = encode_job(plan, job)
    reuse = encode_job(plan, job, reuse_params=True)
    bad_header = [2] + full[1:]
    params_end = p + -(-plan.param_words // p) * p  # header beat + parameter beats
    jobs = [
        reuse,                      # no parameters loaded since reset
        bad_header,                 # reserved header bit set
        full[: params_end - p],     # ends inside the parameters
        full + [0] * p,             # one beat too many
        full,                       # a good job
        reuse,                      # and the parameters it loaded are reused
        full[:p],                   # a header alone
        full[:-p],                  # ends inside the minibatch
        reuse,                      # parameters still valid
    ]
    runs = run_phases(b, plan, [{"jobs": jobs}])
    statuses = [r.result.status for r in runs]
    assert statuses == [STATUS_NO_PARAMS, STATUS_BAD_HEADER, STATUS_SHORT, STATUS_LONG,
                        STATUS_OK, STATUS_OK, STATUS_SHORT, STATUS_SHORT, STATUS_OK]
    for i in (4, 5, 8):
        _check(plan, job, runs[i], reuse=i != 4)
    for i in (0, 1, 2, 3, 6, 7):
        assert runs[i].result.outputs is None


@pytest.mark.parametrize("config", ["tiny", "two_hidden"])
def test_reset_mid_job_leaves_the_kernel_ready(config):
    plan, b = _build(config)
    rep = cycle_report(plan)
    lay = rep.layout
    a, nxt = make_job(plan.spec, 400), make_job(plan.spec, 401, full_range=True)
    loading = lay.header_beats + lay.param_beats // 2
    computing = lay.header_beats + lay.param_beats + lay.batch_beats + rep.compute // 2
    draining = rep.job - 2
    phases = [
        {"jobs": [encode_job(plan, a)], "reset_after": loading},
        {"jobs": [encode_job(plan, a)], "reset_after": computing},
        {"jobs": [encode_job(plan, a)], "reset_after": draining},
        {"jobs": [encode_job(plan, nxt, reuse_params=True),  # reset forgets the parameters
                  encode_job(plan, nxt), encode_job(plan, a, reuse_params=True)]},
    ]
    runs = run_phases(b, plan, phases)
    assert [r.result.status for r in runs] == [STATUS_NO_PARAMS, STATUS_OK, STATUS_OK]
    _check(plan, nxt, runs[1], reuse=False)
    _check(plan, _with_batch(nxt, a), runs[2], reuse=True)


@pytest.mark.parametrize("config", ["tiny", "q6_10", "tiny_wide"])
def test_icarus_agrees(config):
    plan, b = _build(config, "icarus")
    jobs = _standard_jobs(plan, seed=500)
    runs = run_jobs(b, plan, [(sent, reuse) for sent, reuse, _ in jobs])
    for (_, reuse, computed), run in zip(jobs, runs, strict=True):
        _check(plan, computed, run, reuse)


def test_prefixed_design_runs_bit_exact(tmp_path):
    """A design with a module prefix (its top is x_pechain_top) builds and runs from its
    manifest like any other: the flows take the top's name from there."""
    tiny = load_spec("configs/tiny.toml")
    spec = dataclasses.replace(tiny, hardware=dataclasses.replace(tiny.hardware,
                                                                 module_prefix="x_"))
    design = elaborate(spec)
    write_design(design, tmp_path / "d")
    require_iverilog()
    b = build(tmp_path / "d", "icarus")
    assert b.top == "x_pechain_top"
    jobs = _standard_jobs(design.plan, seed=700)
    runs = run_jobs(b, design.plan, [(sent, reuse) for sent, reuse, _ in jobs])
    for (_, reuse, computed), run in zip(jobs, runs, strict=True):
        _check(design.plan, computed, run, reuse)


@pytest.mark.parametrize(("config", "defines"), [
    ("two_hidden", ("PECHAIN_MUL18",)),
    ("two_hidden", ("PECHAIN_MUL18", "PECHAIN_ECP5_DSP")),
    ("tiny", ("PECHAIN_MUL18", "PECHAIN_ECP5_DSP")),
])
def test_ecp5_multipliers_agree(config, defines):
    """The multipliers as the ECP5 timing flow synthesises them compute the same bits and
    cycles: PECHAIN_MUL18, products from registered 18 x 18 pieces (a Q8.24 design's
    operands split in halves; Q4.12 ones are one piece); PECHAIN_ECP5_DSP, the pieces as
    MULT18X18D blocks (their simulation model, cosim/models)."""
    plan, out = _design(config)
    require_iverilog()
    b = build(out, "icarus", defines=defines)
    jobs = _standard_jobs(plan, seed=600)
    runs = run_jobs(b, plan, [(sent, reuse) for sent, reuse, _ in jobs])
    for (_, reuse, computed), run in zip(jobs, runs, strict=True):
        _check(plan, computed, run, reuse)


def _cli(*args: str):
    return run_python(*args, timeout=600)


# Verilator's traced build of even the tiny design takes about 3 minutes: make cosim runs it.
@pytest.mark.parametrize("sim", [pytest.param("verilator", marks=pytest.mark.extended),
                                 "icarus"])
def test_cosim_run_cli_with_waves(tmp_path, sim):
    _, design = _design("tiny")
    if sim == "icarus":
        require_iverilog()
    inputs, out = tmp_path / "in.npz", tmp_path / "out.npz"
    assert _cli("-m", "generator", "inputs", "configs/tiny.toml", "--seed", "5",
                "--full-range", "--out", str(inputs)).returncode == 0
    proc = _cli("-m", "cosim", "run", str(design), "--inputs", str(inputs), "--out", str(out),
                "--waves", "--sim", sim)
    assert proc.returncode == 0, proc.stderr[-3000:]
    spec = load_spec("configs/tiny.toml")
    from generator.contract.npzio import load_job

    expected = golden(spec, load_job(spec, inputs))
    got = load_outputs(spec, out)
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key])
    with np.load(out) as data:
        rep = cycle_report(build_plan(spec))
        assert int(data["cycles_compute"]) == rep.compute
        assert int(data["cycles_job"]) == rep.job
    if sim == "verilator":
        vcd = out.with_suffix(".vcd")
        assert vcd.is_file() and b"$enddefinitions" in vcd.read_bytes()[:5_000_000]
    else:  # Icarus writes FST: a header block (type 0) of 329 bytes, then the rest
        fst = out.with_suffix(".fst")
        head = fst.read_bytes()[:9]
        assert head[0] == 0 and int.from_bytes(head[1:9], "big") == 329


def test_cosim_run_cli_errors(tmp_path):
    _, design = _design("tiny")
    proc = _cli("-m", "cosim", "run", str(tmp_path), "--inputs", "x.npz", "--out", "y.npz")
    assert proc.returncode == 2 and "is not a generated design" in proc.stderr
    bad = tmp_path / "bad.npz"
    np.savez(bad, s=np.zeros(3, np.int32))
    proc = _cli("-m", "cosim", "run", str(design), "--inputs", str(bad), "--out", "y.npz")
    assert_cli_error(proc, "missing array")


def test_cosim_demo_agrees_with_the_golden_model():
    _, design = _design("tiny")
    proc = _cli("-m", "cosim", "demo", "configs/tiny.toml", "--out", str(design))
    assert proc.returncode == 0, proc.stderr[-3000:]
    rep = cycle_report(build_plan(load_spec("configs/tiny.toml")))
    assert "all equal, bit for bit" in proc.stdout
    assert f"measured compute: {rep.compute} cycles" in proc.stdout
    assert f"measured job: {rep.job} cycles" in proc.stdout
    assert f"reusing the loaded parameters: {rep.job_reuse} cycles" in proc.stdout
