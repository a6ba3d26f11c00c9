"""DDPG's host-side pieces: backends, Adam, soft updates, replay, state files."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER, make_spec

from ddpg.adam import Adam
from ddpg.backends import FixedBackend, FloatBackend, make_backend
from ddpg.nets import copy_net, init_net, quantize_net, soft_update
from ddpg.replay import Batch, ReplayBuffer
from ddpg.state import load_state, save_state
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.golden import actor_forward, critic_forward, golden
from generator.contract.layout import Job
from generator.contract.spec import load_spec


def _setup(spec, seed=0):
    rng = np.random.default_rng(seed)
    nets = [init_net(spec.actor_sizes, rng, 0.1), init_net(spec.critic_sizes, rng, 0.1)]
    nets += [copy_net(nets[0]), copy_net(nets[1])]
    for w, b in nets[2] + nets[3]:  # targets differ from the online networks
        w += rng.normal(0, 0.01, w.shape)
        b += rng.normal(0, 0.01, b.shape)
    B, S, A = spec.batch, spec.state_size, spec.action_size
    batch = Batch(rng.normal(0, 1, (B, S)), rng.uniform(-1, 1, (B, A)), rng.normal(-1, 1, B),
                  rng.normal(0, 1, (B, S)), (rng.random(B) < 0.3).astype(float))
    return nets, batch


def test_fixed_backend_is_the_golden_job():
    spec = load_spec(PAPER)
    n = spec.numeric
    (actor, critic, actor_t, critic_t), batch = _setup(spec)
    g = FixedBackend(spec).compute(actor, critic, actor_t, critic_t, batch, 0.98)
    # targets: y = sat(r + mul(gamma * (1 - done), Q'(s', mu'(s')))) on raw values
    s2 = nx.quantize(batch.s2, n)
    q2 = critic_forward(spec, quantize_net(critic_t, n), s2,
                        actor_forward(spec, quantize_net(actor_t, n), s2))
    y = [min(max(int(r) + (int(gm) * int(q) >> n.frac_bits), n.raw_min), n.raw_max)
         for r, gm, q in zip(nx.quantize(batch.r, n),
                             np.where(batch.done > 0, 0, nx.quantize(0.98, n)), q2, strict=True)]
    assert nx.quantize(g.y, n).tolist() == y
    job = Job(quantize_net(actor, n), quantize_net(critic, n), nx.quantize(batch.s, n),
              nx.quantize(batch.a, n), np.array(y, dtype=np.int64))
    out = golden(spec, job)
    for i, (dw, db) in enumerate(g.actor):
        assert np.array_equal(nx.quantize(dw, n), out[f"grad.actor.w{i}"])
        assert np.array_equal(nx.quantize(db, n), out[f"grad.actor.b{i}"])
    for i, (dw, db) in enumerate(g.critic):
        assert np.array_equal(nx.quantize(dw, n), out[f"grad.critic.w{i}"])
        assert np.array_equal(nx.quantize(db, n), out[f"grad.critic.b{i}"])
    assert np.array_equal(nx.quantize(g.q, n), out["q"])


def test_fixed_and_float_backends_agree_closely():
    spec = load_spec(PAPER)
    nets, batch = _setup(spec, seed=3)
    gf = FloatBackend(spec).compute(*nets, batch, 0.98)
    gx = FixedBackend(spec).compute(*nets, batch, 0.98)
    for (fw, _), (xw, _) in zip(gf.critic + gf.actor, gx.critic + gx.actor, strict=True):
        # different tanh (real vs table) and rounding, same structure: close, not equal
        assert np.max(np.abs(fw - xw)) <= 0.05 * np.max(np.abs(fw)) + 1e-4
    assert np.max(np.abs(gf.q - gx.q)) < 1e-3


def test_fixed_policy_is_the_golden_actor():
    spec = load_spec(PAPER)
    (actor, *_), batch = _setup(spec)
    n = spec.numeric
    got = FixedBackend(spec).act(actor, batch.s)
    raw = actor_forward(spec, quantize_net(actor, n), nx.quantize(batch.s, n))
    assert np.array_equal(got, nx.to_float(raw, n))


def test_unknown_backend():
    with pytest.raises(ConfigError, match="unknown backend 'gpu'; choose one of: float, fixed"):
        make_backend("gpu", make_spec())


def test_adam_first_step_and_clipping():
    p = [np.array([1.0, -2.0, 3.0])]
    g = [np.array([0.5, -4.0, 0.0])]
    opt = Adam(lr=0.01)
    opt.step(p, g)
    # bias-corrected first step: -lr * g / (|g| + eps)
    assert np.allclose(p[0], [1.0 - 0.01, -2.0 + 0.01, 3.0], atol=1e-9)
    clipped = Adam(lr=0.01, max_grad_norm=1.0)
    q = [np.array([0.0])]
    clipped.step(q, [np.array([10.0])])
    assert np.isclose(q[0][0], -0.01)
    state = opt.state()
    other = Adam(lr=0.01)
    other.load_state(state)
    p2 = [p[0].copy()]
    opt.step(p, g)
    other.step(p2, g)
    assert np.array_equal(p[0], p2[0])


def test_soft_update():
    rng = np.random.default_rng(0)
    a, b = init_net((3, 4, 2), rng, 0.1), init_net((3, 4, 2), rng, 0.1)
    expect = [
        (0.9 * tw + 0.1 * sw, 0.9 * tb + 0.1 * sb) for (tw, tb), (sw, sb) in zip(a, b, strict=True)
    ]
    soft_update(a, b, 0.1)
    for (w, bb), (ew, eb) in zip(a, expect, strict=True):
        assert np.allclose(w, ew) and np.allclose(bb, eb)


def test_replay_ring_and_state(tmp_path):
    buf = ReplayBuffer(4, 2, 1)
    for i in range(6):
        buf.add(np.full(2, i), np.full(1, i), float(i), np.full(2, i + 1), i == 5)
    assert buf.size == 4 and sorted(buf.r.tolist()) == [2.0, 3.0, 4.0, 5.0]
    save_state(tmp_path / "s.npz", {"buffer": buf.state(), "rng": "x", "n": 3, "t": (1, 2.5)})
    st = load_state(tmp_path / "s.npz")
    other = ReplayBuffer(4, 2, 1)
    other.load_state(st["buffer"])
    assert np.array_equal(other.s, buf.s) and other.next == buf.next and other.size == 4
    assert st["rng"] == "x" and st["n"] == 3 and st["t"] == (1, 2.5)
    rng1, rng2 = np.random.default_rng(5), np.random.default_rng(5)
    assert np.array_equal(buf.sample(8, rng1).r, other.sample(8, rng2).r)
