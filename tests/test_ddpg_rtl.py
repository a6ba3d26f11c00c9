"""The ``rtl`` backend: real DDPG training with every gradient job run by the generated
RTL in Verilator (the compiled streaming harness of cosim/harness.py), bit-identical to
the ``fixed`` backend after every update; the harness itself on saturating jobs and on
its error paths."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import stat

import numpy as np
import pytest
from conftest import ROOT

import arm
from cosim.harness import HarnessError, StreamHarness, build_harness, design_for, open_harness
from ddpg.backends import RtlBackend, make_backend
from ddpg.train import TrainConfig, Trainer
from generator.contract.golden import golden
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec
from generator.hw.cycles import cycle_report
from generator.hw.design import elaborate
from generator.hw.plan import build_plan
from generator.hw.stream import STATUS_BAD_HEADER, STATUS_SHORT, decode_result, encode_job

SMALL = ROOT / "configs" / "arm_small.toml"


def _wide(path, bits: int):
    """A config's spec with another stream width (the harness's wide-port path)."""
    spec = load_spec(path)
    return dataclasses.replace(spec, name=f"{spec.name}_{bits}",
                               hardware=dataclasses.replace(spec.hardware, stream_bits=bits))


@pytest.fixture(scope="module")
def small():
    spec = load_spec(SMALL)
    h = open_harness(spec)
    yield spec, h
    h.close()


def test_small_config_is_arm_sized():
    spec = load_spec(SMALL)
    assert spec.state_size == arm.OBS_SIZE and spec.action_size == 5 and spec.batch == 8
    assert (spec.numeric.int_bits, spec.numeric.frac_bits) == (8, 24)


def _param_hash(agent) -> str:
    h = hashlib.sha256()
    for net in (agent.actor, agent.critic, agent.actor_t, agent.critic_t):
        for w, b in net:
            h.update(np.ascontiguousarray(w, dtype=np.float64).tobytes())
            h.update(np.ascontiguousarray(b, dtype=np.float64).tobytes())
    return h.hexdigest()


def _train(backend: str, run_dir) -> tuple[list[str], Trainer]:
    """Train on the arm, recording a hash of every parameter after every update."""
    cfg = TrainConfig(task="A", backend=backend, design=str(SMALL), episodes=7,
                      warmup_steps=100, demo_episodes=4, checkpoint_every=100)
    trainer = Trainer(cfg, run_dir)
    hashes: list[str] = []
    update = trainer.agent.update

    def recorded(batch):
        out = update(batch)
        hashes.append(_param_hash(trainer.agent))
        return out

    trainer.agent.update = recorded
    trainer.train(progress=False)
    return hashes, trainer


@pytest.mark.rtl
@pytest.mark.slow
def test_rtl_training_is_bit_identical_to_fixed_after_every_update(tmp_path, small):
    fixed, _ = _train("fixed", tmp_path / "fixed")
    rtl, trainer = _train("rtl", tmp_path / "rtl")
    assert isinstance(trainer.backend, RtlBackend)
    assert len(fixed) >= 200 and len(rtl) == len(fixed) == trainer.updates
    first_diff = next((i for i, (a, b) in enumerate(zip(fixed, rtl, strict=True)) if a != b),
                      None)
    assert first_diff is None, f"parameters differ after update {first_diff}"
    assert len(set(rtl)) == len(rtl)  # every update changed the parameters
    # and every job really went through the simulated design
    h = trainer.backend.harness
    assert h.jobs == len(rtl)
    assert h.sim_cycles >= len(rtl) * cycle_report(build_plan(load_spec(SMALL))).job
    trainer.backend.close()


@pytest.mark.rtl
@pytest.mark.parametrize("where", ["arm_small", "tiny_128"])
def test_harness_matches_golden_on_full_range_jobs(where, small):
    if where == "arm_small":
        spec, h = small
        owned = False
    else:  # 4 words a beat: the harness's wide (VlWide) port path
        spec = _wide(ROOT / "configs" / "tiny.toml", 128)
        h, owned = open_harness(spec), True
    try:
        rep = cycle_report(build_plan(spec))
        for seed in range(6):
            job = make_job(spec, seed=seed, full_range=True)
            expected = golden(spec, job)
            for reuse in (False, True):  # reuse: the same parameters, already loaded
                result, cycles = h.run_job(job, reuse_params=reuse)
                assert result.status == 0 and result.outputs is not None
                assert result.outputs.keys() == expected.keys()
                for key, value in expected.items():
                    assert np.array_equal(result.outputs[key], value), (seed, reuse, key)
                assert cycles == (rep.job_reuse if reuse else rep.job)
                assert result.compute_cycles == rep.compute
    finally:
        if owned:
            h.close()


@pytest.mark.rtl
def test_protocol_status_is_reported_and_the_design_recovers(small):
    spec, _ = small
    exe = build_harness(design_for(elaborate(spec)))
    plan = build_plan(spec)
    job = make_job(spec, seed=3)
    with StreamHarness(exe, plan) as h:
        with pytest.raises(HarnessError, match="status 3 .reuse requested but no parameters"):
            h.outputs(job, reuse_params=True)  # nothing loaded yet
        words = encode_job(plan, job)
        bad = [words[0] | 2] + words[1:]
        assert decode_result(plan, list(map(int, h.run(bad).words))).status == STATUS_BAD_HEADER
        assert decode_result(plan, list(map(int, h.run(words[:7]).words))).status == STATUS_SHORT
        expected = golden(spec, job)
        got = h.outputs(job)
        assert all(np.array_equal(got[k], expected[k]) for k in expected)


@pytest.mark.rtl
def test_harness_errors_raise_instead_of_hanging(small, tmp_path):
    spec, _ = small
    exe = build_harness(design_for(elaborate(spec)))
    plan = build_plan(spec)
    job = make_job(spec, seed=0)
    # the design does not finish within the cycle budget: an error record, exit status 3
    h = StreamHarness(exe, plan, cycle_budget=100)
    with pytest.raises(HarnessError, match=r"(?s)no complete output frame after 100 cycles"
                                           r".*exit status 3"):
        h.outputs(job)
    # a harness that never answers: a timeout, not a hang
    mute = tmp_path / "mute"
    mute.write_text("#!/bin/sh\nexec sleep 60\n")
    mute.chmod(mute.stat().st_mode | stat.S_IEXEC)
    with pytest.raises(HarnessError, match="no reply within 0.5 s"):
        StreamHarness(mute, plan, timeout=0.5)
    # a harness that dies after its greeting: the short output is an error (or, when it
    # has already exited by the time the job is sent, the dead process is)
    dies = tmp_path / "dies"
    dies.write_text("#!/bin/sh\nprintf 'PCHN\\001\\000\\000\\000\\001\\000\\000\\000'\n"
                    "echo 'simulated crash' >&2\nexit 7\n")
    dies.chmod(dies.stat().st_mode | stat.S_IEXEC)
    h = StreamHarness(dies, plan, timeout=5)
    with pytest.raises(HarnessError, match="(?s)(output ended|cannot send|not running)"
                                           ".*exit status 7"
                                           ".*simulated crash") as err:
        h.outputs(job)
    assert "simulated crash" in str(err.value)
    assert os.path.exists(exe)


@pytest.mark.rtl
def test_make_backend_rtl_runs_the_job_through_the_rtl(small):
    spec, h = small
    backend = make_backend("rtl", spec)
    try:
        job = make_job(spec, seed=11, full_range=True)
        got = backend.run_job(job)
        expected = golden(spec, job)
        assert all(np.array_equal(got[k], expected[k]) for k in expected)
        assert backend.harness.jobs == 1
        assert backend.harness.sim_cycles >= cycle_report(build_plan(spec)).job
    finally:
        backend.close()
