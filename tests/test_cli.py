"""The file interface end to end: inputs -> golden through the CLI, and bad npz files."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from conftest import PAPER, assert_cli_error, run_python

from generator.contract.golden import golden
from generator.contract.npzio import META_KEYS, load_job, load_outputs
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec


def run(*args: str) -> subprocess.CompletedProcess:
    return run_python("-m", "generator", *args)


@pytest.mark.parametrize("full_range", [False, True])
def test_inputs_golden_round_trip(tmp_path, full_range):
    spec = load_spec(PAPER)
    inp, out = tmp_path / "in.npz", tmp_path / "out.npz"
    flags = ["--full-range"] if full_range else []
    assert run("inputs", str(PAPER), "--seed", "7", *flags, "--out", str(inp)).returncode == 0
    proc = run("golden", str(PAPER), "--inputs", str(inp), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    with np.load(inp) as data:  # int32 arrays, and the design the job was made for
        assert all(data[k].dtype == np.int32 for k in data.files if k not in META_KEYS)
        assert str(data["__config_hash__"]) == spec.config_hash()
    expected = golden(spec, make_job(spec, 7, full_range=full_range))
    got = load_outputs(spec, out)
    assert list(got) == list(expected)
    for key in expected:
        assert np.array_equal(got[key], expected[key]), key
    job = load_job(spec, inp)
    assert np.array_equal(job.s, make_job(spec, 7, full_range=full_range).s)


def _tamper(src, dst, fn):
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    fn(arrays)
    np.savez(dst, **arrays)


TAMPER = [
    ("missing key", lambda a: a.pop("y"), "missing array 'y'"),
    ("unknown key", lambda a: a.update(extra=np.zeros(1, np.int32)), "unknown array 'extra'"),
    ("wrong dtype", lambda a: a.update(s=a["s"].astype(np.float32)), "dtype float32"),
    ("wrong shape", lambda a: a.update(s=a["s"][:, :-1]), "'s' has shape"),
    ("int64", lambda a: a.update(y=a["y"].astype(np.int64)), "must be int32"),
]


@pytest.mark.parametrize(
    "fn,message", [(f, m) for _, f, m in TAMPER], ids=[i for i, _, _ in TAMPER]
)
def test_bad_npz_is_a_clear_error(tmp_path, fn, message):
    inp = tmp_path / "in.npz"
    assert run("inputs", str(PAPER), "--out", str(inp)).returncode == 0
    _tamper(inp, tmp_path / "bad.npz", fn)
    proc = run("golden", str(PAPER), "--inputs", str(tmp_path / "bad.npz"), "--out", "x.npz")
    assert_cli_error(proc, message)


def test_out_of_range_values_rejected(tmp_path):
    cfg = tmp_path / "q4.toml"
    cfg.write_text(
        PAPER.read_text()
        .replace("int_bits = 8", "int_bits = 4")
        .replace("frac_bits = 24", "frac_bits = 12")
    )
    inp = tmp_path / "in.npz"
    assert run("inputs", str(PAPER), "--full-range", "--out", str(inp)).returncode == 0
    proc = run("golden", str(cfg), "--inputs", str(inp), "--out", str(tmp_path / "o.npz"))
    assert_cli_error(proc, "was made for design 'paper'")  # it says which design it is for
    # without that record (a file from another tool) the values themselves are checked
    _tamper(inp, inp, lambda a: [a.pop(k) for k in META_KEYS])
    proc = run("golden", str(cfg), "--inputs", str(inp), "--out", str(tmp_path / "o.npz"))
    assert proc.returncode == 2
    assert "outside the 16-bit raw range" in proc.stderr


def test_missing_and_garbage_npz(tmp_path):
    proc = run("golden", str(PAPER), "--inputs", str(tmp_path / "none.npz"), "--out", "o.npz")
    assert proc.returncode == 2 and "npz file not found" in proc.stderr
    (tmp_path / "junk.npz").write_text("not a zip")
    proc = run("golden", str(PAPER), "--inputs", str(tmp_path / "junk.npz"), "--out", "o.npz")
    assert proc.returncode == 2 and "cannot read" in proc.stderr


def test_bad_arguments_exit_2():
    assert run("golden", str(PAPER)).returncode == 2
    assert run("frobnicate").returncode == 2
    proc = run("inputs", str(PAPER), "--seed", "x", "--out", "o.npz")
    assert proc.returncode == 2 and "'x' is not a whole number >= 0" in proc.stderr


def test_unwritable_output(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    proc = run("inputs", str(PAPER), "--out", str(blocker / "sub" / "in.npz"))
    assert proc.returncode == 2 and "cannot write" in proc.stderr
