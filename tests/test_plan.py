"""The hardware plan: its dataflow computes the golden model, its counts are the kernel's."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from conftest import CONFIGS

from generator.cli import main as generator_main
from generator.contract.errors import ConfigError
from generator.contract.golden import golden
from generator.contract.kernel import FixedArith, gradient_job
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec
from generator.hw.cycles import compute_cycles, cycle_report, pass_schedule
from generator.hw.interpreter import run_plan
from generator.hw.plan import build_plan

# the plan is what the RTL is generated from: part of the hardware regression (make cosim)
pytestmark = pytest.mark.hardware


def _spec(name: str):
    return load_spec(f"configs/{name}.toml")


def _with_hw(spec, **changes):
    return dataclasses.replace(spec, hardware=dataclasses.replace(spec.hardware, **changes))


@pytest.mark.parametrize("config", CONFIGS)
@pytest.mark.parametrize("full_range", [False, True], ids=["realistic", "full-range"])
def test_plan_dataflow_is_the_golden_model(config, full_range):
    spec = _spec(config)
    plan = build_plan(spec)
    for seed in range(3):
        job = make_job(spec, seed, full_range=full_range)
        expected, got = golden(spec, job), run_plan(plan, job)
        assert list(got) == list(expected)
        for key in expected:
            np.testing.assert_array_equal(got[key], expected[key], err_msg=f"{config} {key}")


@pytest.mark.parametrize("k", [1, 2, 5, 7, 108])
def test_any_k_gives_the_same_results(k):
    """K only changes the schedule: K = 1, K = N and K not dividing N all agree."""
    spec = _with_hw(_spec("paper"), k=k)
    job = make_job(spec, 11, full_range=True)
    got, expected = run_plan(build_plan(spec), job), golden(spec, job)
    for key in expected:
        np.testing.assert_array_equal(got[key], expected[key])


class _Counting(FixedArith):
    """FixedArith that counts the fixed-point multiplications the kernel asks for."""

    count = 0

    def dense(self, x, w, b):
        _Counting.count += x.shape[0] * w.size
        return super().dense(x, w, b)

    def grad_weights(self, delta, x):
        _Counting.count += delta.shape[0] * delta.shape[1] * x.shape[1]
        return super().grad_weights(delta, x)

    def input_error(self, w, delta):
        _Counting.count += delta.shape[0] * w.size
        return super().input_error(w, delta)

    def scale(self, a, b):
        _Counting.count += np.size(a)
        return super().scale(a, b)

    def tanh(self, z):
        _Counting.count += np.size(z)
        return super().tanh(z)

    def tanh_deriv(self, y):
        _Counting.count += np.size(y)
        return super().tanh_deriv(y)


@pytest.mark.parametrize("config", CONFIGS)
def test_multiplications_are_the_kernels(config):
    """The chain performs every multiplication of the kernel semantics except the
    through-critic's output layer, whose value the actor pass never uses."""
    spec = _spec(config)
    plan = build_plan(spec)
    job = make_job(spec, 0)
    _Counting.count = 0
    gradient_job(_Counting(spec.numeric), job.actor, job.critic, job.s, job.a, job.y)
    skipped = spec.batch * spec.critic_sizes[-2] * spec.critic_sizes[-1]
    assert plan.multiplications_per_job == _Counting.count - skipped


def test_paper_chain():
    """The paper design: distributive -> collective per pass, the through-critic fused."""
    plan = build_plan(_spec("paper"))
    names = [p.name for p in plan.passes]
    assert names == ["critic_fwd1", "critic_bwd1", "actor_fwd1", "through_bwd1", "actor_bwd1"]
    by = {p.name: p for p in plan.passes}
    assert by["critic_fwd1"].source.tap.by == "row" and by["critic_fwd1"].collective.relu_in
    assert by["critic_bwd1"].source.tap.by == "col" and by["critic_bwd1"].collective is None
    assert by["through_bwd1"].mask_dot is not None  # forward and backward in one pass
    assert by["actor_bwd1"].deps == ("actor_fwd1", "through_bwd1")
    assert all(p.k == 6 and p.groups == 18 for p in plan.passes)


def test_schedule_overlaps_samples():
    """Samples are pipelined: a dependent pass starts sample b before its producer ends."""
    plan = build_plan(_spec("paper"))
    sched = pass_schedule(plan)
    fwd, bwd = sched["critic_fwd1"], sched["critic_bwd1"]
    assert bwd[0] < fwd[-1]  # sample 0 back-propagates while later samples go forward
    total = compute_cycles(plan)
    assert total == max(max(v) for v in sched.values()) + 1
    serial = sum(plan.spec.batch * p.groups for p in plan.passes)
    assert total < serial / 2  # critic and actor passes, and the samples, overlap
    rep = cycle_report(plan)
    assert rep.ideal < rep.compute < 1.5 * rep.ideal


def test_wide_stream_cuts_io_only():
    narrow = build_plan(_spec("paper"))
    wide = build_plan(_with_hw(_spec("paper"), stream_bits=512))
    a, b = cycle_report(narrow), cycle_report(wide)
    assert a.compute == b.compute
    assert b.layout.param_beats == -(-narrow.param_words // 16)
    assert b.job < a.job / 8


def test_unknown_pass_in_k_pass():
    spec = _with_hw(_spec("tiny"), k_pass=(("critic_fwd9", 2),))
    with pytest.raises(ConfigError, match=r"k_pass.critic_fwd9.*passes: actor_bwd1"):
        build_plan(spec)


def test_k_above_stream_length():
    spec = _with_hw(_spec("tiny"), k_pass=(("actor_fwd1", 6),))
    with pytest.raises(ConfigError, match=r"k_pass.actor_fwd1' = 6 exceeds .* 1 to 5"):
        build_plan(spec)


def test_global_k_is_capped_per_pass():
    plan = build_plan(_with_hw(_spec("tiny"), k=50))
    assert all(p.k == p.length and p.groups == 1 for p in plan.passes)


def test_batch_one_is_rejected():
    spec = dataclasses.replace(_spec("tiny"), batch=1)
    with pytest.raises(ConfigError, match="batch >= 2"):
        build_plan(spec)


@pytest.mark.parametrize(
    ("hardware", "message"),
    [
        ("k = 0", "'hardware.k' must be a positive integer"),
        ("stream_bits = 48", "'hardware.stream_bits' = 48; allowed: a multiple of 32"),
        ("stream_bits = 2048", "from 32 to 1024"),
        ("k_pass = 3", "'hardware.k_pass' must be a table"),
        ("k_pass = { actor_fwd1 = 0 }", "'hardware.k_pass.actor_fwd1' must be a positive"),
        ("k_pass = { nope = 2 }", "no such pass in this design"),
        ("kk = 2", "unknown key 'hardware.kk'"),
    ],
)
def test_bad_hardware_keys_exit_2(tmp_path, capsys, hardware, message):
    text = Path("configs/tiny.toml").read_text()
    text = text[: text.index("[hardware]")] + f"[hardware]\n{hardware}\n"
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    assert generator_main(["generate", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
