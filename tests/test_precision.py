"""bench.precision: what a number format does to one update's arithmetic, on a run's data."""

from __future__ import annotations

import pytest
from conftest import ROOT, assert_cli_error, run_python

from bench.precision import measure, run_settings
from ddpg.state import load_state
from ddpg.train import TrainConfig, Trainer
from generator.contract.spec import load_spec

PREC = ROOT / "configs" / "precision"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    Trainer(TrainConfig(task="A", episodes=12, warmup_steps=150, checkpoint_every=4),
            run).train(progress=False)
    return run


def test_a_wide_format_matches_the_float_reference_and_a_narrow_one_does_not(trained):
    state, settings = load_state(trained / "state.npz"), run_settings(trained)
    wide = measure(state, load_spec(PREC / "q8_24.toml"), 20, settings)
    narrow = measure(state, load_spec(PREC / "q3_6.toml"), 20, settings)
    # Q8.24 differs from float64 only by its rounding and the tanh table
    assert wide.grad_cos["critic"] > 0.999 and wide.grad_err["critic"] < 0.01
    assert wide.sat_inputs == wide.sat_targets == wide.zero_params == 0.0
    # with 6 fraction bits (LSB 1/64) small parameters vanish and the gradients drift
    assert narrow.zero_params > 0.05
    assert narrow.grad_err["critic"] > 10 * wide.grad_err["critic"]
    assert narrow.grad_underflow["critic"] > wide.grad_underflow["critic"]
    # the same Adam state in a coarser format's LSBs: 2^18 times smaller a step
    assert wide.step_lsb["actor"] == pytest.approx(narrow.step_lsb["actor"] * 2 ** 18)


def test_the_cli_writes_its_table_and_refuses_bad_input(trained, tmp_path):
    out = tmp_path / "numerics.md"
    proc = run_python("-m", "bench.precision", str(trained), str(PREC / "q8_24.toml"),
                      str(PREC / "q4_12.toml"), "--batches", "4", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    rows = [line for line in out.read_text().splitlines() if line.startswith("| Q")]
    assert [r.split(" | ")[0] for r in rows] == ["| Q8.24", "| Q4.12"]
    assert_cli_error(run_python("-m", "bench.precision", str(tmp_path / "none"),
                                str(PREC / "q8_24.toml")), "none")
    assert_cli_error(run_python("-m", "bench.precision", str(trained),
                                str(ROOT / "configs" / "tiny.toml")),
                     "its networks do not have the run's shapes")
    assert_cli_error(run_python("-m", "bench.precision", str(trained),
                                str(PREC / "q8_24.toml"), "--batches", "0"),
                     "--batches must be >= 1")
