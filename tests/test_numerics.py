"""Every operation of the numeric contract against a Python-int reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyref import PyFixed

from generator.contract import numerics as nx
from generator.contract.kernel import FixedArith
from generator.contract.spec import NumericSpec

FORMATS = [
    NumericSpec(8, 24, "floor"),
    NumericSpec(8, 24, "nearest"),
    NumericSpec(4, 12, "floor", tanh_range=2.0, tanh_segments=64),
    NumericSpec(2, 14, "nearest", tanh_range=2.0, tanh_segments=128),
    NumericSpec(16, 16, "floor", tanh_range=8.0, tanh_segments=16),
    NumericSpec(3, 5, "nearest", tanh_range=4.0, tanh_segments=8),
]
IDS = [f"Q{n.int_bits}.{n.frac_bits}-{n.rounding}" for n in FORMATS]


def raws(n: NumericSpec):
    """Raw values over the whole range, with the extremes and zero well represented."""
    return st.one_of(
        st.integers(n.raw_min, n.raw_max),
        st.sampled_from([n.raw_min, n.raw_min + 1, -1, 0, 1, n.raw_max - 1, n.raw_max]),
    )


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_mul_matches_python_ints(n, data):
    ref = PyFixed(n)
    a = data.draw(st.lists(raws(n), min_size=1, max_size=16))
    b = data.draw(st.lists(raws(n), min_size=len(a), max_size=len(a)))
    got = nx.mul(np.array(a, np.int64), np.array(b, np.int64), n)
    assert [int(v) for v in got] == [ref.mul(x, y) for x, y in zip(a, b, strict=True)]


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=300, deadline=None)
@given(v=st.integers(-(2**40), 2**40))
def test_sat_clamps_to_width(n, v):
    assert int(nx.sat(np.int64(v), n)) == min(max(v, -(2 ** (n.width - 1))), 2 ** (n.width - 1) - 1)


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=300, deadline=None)
@given(x=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
def test_quantize_rounds_half_up_and_saturates(n, x):
    ref = PyFixed(n)
    assert int(nx.quantize(x, n)) == ref.quantize(x)
    assert nx.quantize_scalar(x, n) == ref.quantize(x)


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
def test_quantize_ties_go_up(n):
    half_lsb = 0.5 / n.one
    assert int(nx.quantize(half_lsb, n)) == 1
    assert int(nx.quantize(-half_lsb, n)) == 0
    assert int(nx.quantize(1e30, n)) == n.raw_max
    assert int(nx.quantize(-1e30, n)) == n.raw_min


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_dense_sums_exactly_then_saturates(n, data):
    ref = PyFixed(n)
    rows = data.draw(st.integers(1, 4))
    cols = data.draw(st.integers(1, 6))
    w = [data.draw(st.lists(raws(n), min_size=cols, max_size=cols)) for _ in range(rows)]
    b = data.draw(st.lists(raws(n), min_size=rows, max_size=rows))
    x = data.draw(st.lists(raws(n), min_size=cols, max_size=cols))
    got = FixedArith(n).dense(np.array([x], np.int64), np.array(w, np.int64), np.array(b, np.int64))
    assert [int(v) for v in got[0]] == ref.dense(x, w, b)


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=400, deadline=None)
@given(data=st.data())
def test_tanh_matches_contract(n, data):
    ref = PyFixed(n)
    r_raw = int(n.tanh_range * n.one)
    near = st.integers(-r_raw - 4, r_raw + 4)  # dense sampling of the table's domain
    z = data.draw(st.lists(st.one_of(raws(n), near), min_size=1, max_size=32))
    got = nx.tanh_pwl(np.array(z, np.int64), n)
    assert [int(v) for v in got] == [ref.tanh(v) for v in z]


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
def test_tanh_at_breakpoints_and_ends(n):
    """At every breakpoint x_k the output is exactly the table entry t_k."""
    table = nx.tanh_table(n)
    seg = 1 << n.tanh_index_shift
    r_raw = int(n.tanh_range * n.one)
    knots = -r_raw + seg * np.arange(n.tanh_segments, dtype=np.int64)
    assert np.array_equal(nx.tanh_pwl(knots, n), table[:-1])
    assert int(nx.tanh_pwl(np.int64(n.raw_min), n)) == table[0]
    if n.raw_max >= r_raw:  # z >= R is representable: the top entry holds from R on
        assert int(nx.tanh_pwl(np.int64(r_raw), n)) == table[-1]
        assert int(nx.tanh_pwl(np.int64(n.raw_max), n)) == table[-1]


def test_tanh_close_to_real_tanh():
    """Q8.24, R=4, n=256: inside [-R, R) the error is the interpolation error
    h^2/8 * max|tanh''| plus rounding; outside it is 1 - tanh(R) at most."""
    n = FORMATS[0]
    z = np.arange(-6 * n.one, 6 * n.one, 997, dtype=np.int64)
    err = np.abs(nx.to_float(nx.tanh_pwl(z, n), n) - np.tanh(nx.to_float(z, n)))
    inside = np.abs(nx.to_float(z, n)) < n.tanh_range
    h = 2 * n.tanh_range / n.tanh_segments
    bound_inside = h * h / 8 * (4 / (3 * math.sqrt(3))) + 2 / n.one
    assert err[inside].max() <= bound_inside
    assert err[~inside].max() <= 1 - math.tanh(n.tanh_range) + 1 / n.one


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_tanh_derivative(n, data):
    ref = PyFixed(n)
    y = data.draw(st.lists(raws(n), min_size=1, max_size=16))
    got = nx.tanh_deriv(np.array(y, np.int64), n)
    assert [int(v) for v in got] == [ref.dtanh(v) for v in y]


@pytest.mark.parametrize("n", FORMATS, ids=IDS)
def test_tanh_is_monotonic(n):
    """Monotonic outputs make tanh' meaningful and mean the interpolation never overshoots."""
    r_raw = int(n.tanh_range * n.one)
    step = max(1, (2 * r_raw) // 100_000)
    z = np.arange(max(n.raw_min, -r_raw - 8), min(n.raw_max, r_raw + 8), step, dtype=np.int64)
    y = nx.tanh_pwl(z, n)
    assert np.all(np.diff(y) >= 0)
