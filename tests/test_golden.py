"""The golden model against an independent Python-int implementation, the float
reference, and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER, make_spec
from pyref import pyref_job

from generator.contract import numerics as nx
from generator.contract.golden import golden, reference
from generator.contract.kernel import FloatArith, forward
from generator.contract.layout import Job, output_shapes
from generator.contract.random_jobs import make_job
from generator.contract.spec import load_spec

SMALL = {
    "tiny": {},
    "nearest": {"numeric_rounding": "nearest"},
    "two-hidden": {"network_actor_hidden": [6, 3], "network_critic_hidden": [5, 4]},
    "no-hidden": {"network_actor_hidden": [], "network_critic_hidden": []},
    "q4.12": {
        "numeric_int_bits": 4,
        "numeric_frac_bits": 12,
        "numeric_tanh_range": 2.0,
        "numeric_tanh_segments": 64,
    },
    "q3.13-nearest-batch1": {
        "numeric_int_bits": 3,
        "numeric_frac_bits": 13,
        "numeric_rounding": "nearest",
        "network_batch": 1,
    },
    "odd": {
        "network_state_size": 7,
        "network_action_size": 3,
        "network_batch": 5,
        "network_actor_hidden": [11],
        "network_critic_hidden": [9],
    },
}


def _as_lists(out: dict[str, np.ndarray]) -> dict[str, list]:
    return {k: v.tolist() for k, v in out.items()}


@pytest.mark.parametrize("full_range", [False, True], ids=["realistic", "full-range"])
@pytest.mark.parametrize("name", list(SMALL))
def test_golden_matches_python_ints(name, full_range):
    spec = make_spec(**SMALL[name])
    for seed in range(3):
        job = make_job(spec, seed, full_range=full_range)
        assert _as_lists(golden(spec, job)) == pyref_job(spec.numeric, job)


@pytest.mark.parametrize("full_range", [False, True], ids=["realistic", "full-range"])
def test_golden_matches_python_ints_paper(full_range):
    spec = load_spec(PAPER)
    job = make_job(spec, 11, full_range=full_range)
    assert _as_lists(golden(spec, job)) == pyref_job(spec.numeric, job)


def test_output_shapes_and_range():
    spec = load_spec(PAPER)
    out = golden(spec, make_job(spec, 0))
    shapes = output_shapes(spec)
    assert list(out) == list(shapes)
    for key, arr in out.items():
        assert arr.shape == shapes[key], key
        assert arr.dtype == np.int64


def test_full_range_jobs_saturate_and_stay_in_range():
    """Full-range inputs must drive outputs onto both rails, and never beyond them."""
    spec = load_spec(PAPER)
    n = spec.numeric
    rails = {n.raw_min: 0, n.raw_max: 0}
    for seed in range(4):
        for arr in golden(spec, make_job(spec, seed, full_range=True)).values():
            assert arr.min() >= n.raw_min and arr.max() <= n.raw_max
            for rail in rails:
                rails[rail] += int(np.sum(arr == rail))
    assert rails[n.raw_min] > 0 and rails[n.raw_max] > 0


# Documented in docs/numerics.md ("Quantisation error"): on realistic jobs every output
# of the golden model is within this fraction of the output's largest float magnitude,
# plus a few LSB, of the float reference with the same piecewise-linear tanh.
REL_BOUND = 2.0**-10
ABS_BOUND_LSB = 512


@pytest.mark.parametrize("name", ["paper", "two-hidden", "q4.12"])
def test_golden_close_to_float_reference(name):
    spec = load_spec(PAPER) if name == "paper" else make_spec(**SMALL[name])
    n = spec.numeric
    worst = 0.0
    for seed in range(20):
        job = make_job(spec, seed)
        out, ref = golden(spec, job), reference(spec, job, tanh="pwl")
        for key in out:
            scale = np.max(np.abs(ref[key]))
            err = np.max(np.abs(nx.to_float(out[key], n) - ref[key]))
            allowed = REL_BOUND * scale + ABS_BOUND_LSB / n.one
            assert err <= allowed, (seed, key, err, allowed)
            worst = max(worst, err / allowed)
    assert worst > 0  # the comparison saw real quantisation error, not identical copies


def _losses(spec, job_f: Job):
    """The DDPG losses whose gradients the kernel computes, in float64 with real tanh."""
    arith = FloatArith(spec.numeric, "exact")
    batch = job_f.s.shape[0]

    def critic_loss(critic):
        u = np.concatenate([job_f.s, job_f.a], axis=1)
        q = forward(arith, critic, u, out_tanh=False).output[:, 0]
        return np.sum((q - job_f.y) ** 2) / batch

    def actor_loss(actor):
        mu = forward(arith, actor, job_f.s, out_tanh=True).output
        u = np.concatenate([job_f.s, mu], axis=1)
        return -np.sum(forward(arith, job_f.critic, u, out_tanh=False).output) / batch

    return critic_loss, actor_loss


@pytest.mark.parametrize("name", ["tiny", "two-hidden", "odd"])
def test_float_reference_matches_finite_differences(name):
    spec = make_spec(**SMALL[name])
    job = make_job(spec, 5)
    job_f = job.map(lambda v: nx.to_float(v, spec.numeric))
    grads = reference(spec, job, tanh="exact")
    critic_loss, actor_loss = _losses(spec, job_f)
    rng = np.random.default_rng(0)
    h = 1e-6
    for net, loss, layers in (
        ("critic", critic_loss, job_f.critic),
        ("actor", actor_loss, job_f.actor),
    ):
        for li, (w, b) in enumerate(layers):
            for kind, param in (("w", w), ("b", b)):
                analytic = grads[f"grad.{net}.{kind}{li}"]
                for _ in range(6):
                    idx = tuple(int(rng.integers(d)) for d in param.shape)
                    old = param[idx]
                    param[idx] = old + h
                    up = loss(layers)
                    param[idx] = old - h
                    down = loss(layers)
                    param[idx] = old
                    numeric = (up - down) / (2 * h)
                    assert abs(numeric - analytic[idx]) <= 1e-6 + 1e-5 * abs(numeric), (
                        net,
                        kind,
                        li,
                        idx,
                        numeric,
                        analytic[idx],
                    )


def test_same_seed_same_job():
    spec = load_spec(PAPER)
    a, b = make_job(spec, 3).to_arrays(), make_job(spec, 3).to_arrays()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    c = make_job(spec, 4).to_arrays()
    assert not all(np.array_equal(a[k], c[k]) for k in a)
