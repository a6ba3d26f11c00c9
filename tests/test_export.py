"""Policy transfer: the generated C policy is bit-exact with the golden actor."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import PAPER, ROOT

from ddpg.export import export, load_checkpoint
from ddpg.nets import init_net, quantize_net
from ddpg.state import save_state
from generator.contract import numerics as nx
from generator.contract.golden import actor_forward
from generator.contract.spec import load_spec

GCC = shutil.which("gcc") or "gcc"  # the supported machine has gcc; a missing one fails loudly

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _checkpoint(tmp_path, design_toml: str, spec, scale: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    actor = init_net(spec.actor_sizes, rng, out_scale=0.5)
    actor = [(w * scale, b * scale) for w, b in actor]
    path = tmp_path / "ep00100.npz"
    save_state(path, {"actor": actor, "episode": 100, "design_toml": design_toml,
                      "task": "A", "backend": "fixed"})
    return path


def _build(tmp_path, ckpt):
    out = tmp_path / "fw"
    export(ckpt, out)
    lib = out / "libpolicy.so"
    subprocess.run([GCC, *CFLAGS, "-shared", "-fPIC", "-o", str(lib), str(out / "policy.c"),
                    "-lm"], check=True, capture_output=True, text=True)
    subprocess.run([GCC, *CFLAGS, "-c", "-o", str(out / "loop.o"), str(out / "control_loop.c")],
                   check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


def _c_policy(lib, spec, obs_raw: np.ndarray) -> np.ndarray:
    obs = np.ascontiguousarray(obs_raw, dtype=np.int32)
    out = np.zeros(spec.action_size, dtype=np.int32)
    lib.pechain_policy_raw(obs.ctypes.data_as(ctypes.c_void_p), out.ctypes.data_as(ctypes.c_void_p))
    return out


DESIGNS = {
    "paper": PAPER.read_text(),
    "nearest-two-hidden-q4.12": """
name = "small"
[network]
state_size = 6
action_size = 5
batch = 4
actor_hidden = [9, 7]
critic_hidden = [5]
[numeric]
int_bits = 4
frac_bits = 12
rounding = "nearest"
tanh_range = 2.0
tanh_segments = 64
""",
}


@pytest.mark.parametrize("design", list(DESIGNS))
@pytest.mark.parametrize("scale", [1.0, 40.0], ids=["realistic", "saturating"])
def test_c_policy_bit_exact(tmp_path, design, scale):
    text = DESIGNS[design]
    cfg = tmp_path / "d.toml"
    cfg.write_text(text)
    spec = load_spec(cfg)
    lib = _build(tmp_path, _checkpoint(tmp_path, text, spec, scale))
    ckpt = load_checkpoint(tmp_path / "ep00100.npz")
    raw_actor = quantize_net(ckpt.actor, spec.numeric)
    n = spec.numeric
    rng = np.random.default_rng(1)
    obs = np.concatenate([
        nx.quantize(rng.normal(0, 1, (300, spec.state_size)), n),
        rng.integers(n.raw_min, n.raw_max, (300, spec.state_size), endpoint=True),
    ])
    expected = actor_forward(spec, raw_actor, obs)
    got = np.stack([_c_policy(lib, spec, o) for o in obs])
    assert np.array_equal(got, expected)
    # the sweep really reached both tanh rails, and (with realistic weights) the interior;
    # with the saturating weights every hidden sum is on a rail, so the interior is not asserted
    assert (expected == nx.tanh_table(n)[-1]).any() and (expected == nx.tanh_table(n)[0]).any()
    if scale == 1.0:
        assert (np.abs(expected) < n.one // 2).any()


def test_c_quantize_matches_python(tmp_path):
    spec = load_spec(PAPER)
    lib = _build(tmp_path, _checkpoint(tmp_path, PAPER.read_text(), spec, 1.0))
    lib.pechain_quantize.restype = ctypes.c_int32
    lib.pechain_quantize.argtypes = [ctypes.c_double]
    rng = np.random.default_rng(2)
    xs = np.concatenate([rng.normal(0, 3, 2000), rng.normal(0, 1e3, 200),
                         (np.arange(-50, 50) + 0.5) / spec.numeric.one, [1e300, -1e300, 0.0]])
    expected = nx.quantize(xs, spec.numeric)
    assert [lib.pechain_quantize(float(x)) for x in xs] == expected.tolist()


def test_export_cli_errors(tmp_path):
    run = [sys.executable, "-m", "ddpg", "export"]
    proc = subprocess.run([*run, str(tmp_path / "none.npz")], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 2 and "checkpoint not found" in proc.stderr
    (tmp_path / "bad.npz").write_bytes(b"garbage")
    proc = subprocess.run([*run, str(tmp_path / "bad.npz")], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 2 and "not a pechain actor checkpoint" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_generated_c_is_deterministic(tmp_path):
    spec = load_spec(PAPER)
    ckpt = _checkpoint(tmp_path, PAPER.read_text(), spec, 1.0)
    export(ckpt, tmp_path / "a")
    export(ckpt, tmp_path / "b")
    for name in ("policy.c", "policy.h"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
