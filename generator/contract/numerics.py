"""The numeric contract: what every fixed-point operation of the accelerator computes.

This module is the single definition that the golden model, the RTL templates and
the exported firmware implement; ``docs/numerics.md`` states the same rules in
prose. Values are raw two's-complement integers (numpy ``int64`` arrays or Python
ints) of a Q<I>.<F> format of width W = I + F.

- ``quantize(x)``: float -> raw, ``floor(x * 2^F + 0.5)`` then saturate.
- ``sat(v)``: clamp to ``[-2^(W-1), 2^(W-1) - 1]``.
- ``mul(a, b)``: exact product rescaled to F fractional bits, not saturated:
  ``floor(a*b / 2^F)`` (``floor``) or ``floor((a*b + 2^(F-1)) / 2^F)`` (``nearest``).
- dot products sum rescaled products exactly and saturate once when stored.
- tanh: piecewise linear on ``[-R, R)`` with n equal segments; tanh' = ``sat(one - mul(y, y))``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .spec import NumericSpec

Raw = np.ndarray  # int64 array of raw values


def quantize(x: float | np.ndarray, n: NumericSpec) -> np.ndarray:
    """Host-side float -> raw: round half up to the nearest LSB, then saturate."""
    scaled = np.floor(np.asarray(x, dtype=np.float64) * float(1 << n.frac_bits) + 0.5)
    # np.clip's semantics (NaN stays NaN), without its wrapper's cost on small arrays
    clipped = np.minimum(np.maximum(scaled, float(n.raw_min)), float(n.raw_max))
    return clipped.astype(np.int64)


def quantize_scalar(x: float, n: NumericSpec) -> int:
    """:func:`quantize` for one Python float, computed in exact integer arithmetic."""
    v = math.floor(x * (1 << n.frac_bits) + 0.5)
    return min(max(v, n.raw_min), n.raw_max)


def to_float(raw: np.ndarray | int, n: NumericSpec) -> np.ndarray:
    """Raw -> float, exact (every W <= 32 raw value is a float64)."""
    return np.asarray(raw, dtype=np.float64) / float(1 << n.frac_bits)


def sat(v: np.ndarray | int, n: NumericSpec) -> np.ndarray:
    """Saturate to the W-bit range."""
    return np.minimum(np.maximum(v, n.raw_min), n.raw_max)  # np.clip is slower on small arrays


def rescale(product: np.ndarray, n: NumericSpec) -> np.ndarray:
    """Rescale an exact product of two raw values back to F fractional bits."""
    if n.rounding == "nearest":
        product = product + (1 << (n.frac_bits - 1))
    return np.right_shift(product, n.frac_bits)


def mul(a: np.ndarray | int, b: np.ndarray | int, n: NumericSpec) -> np.ndarray:
    """Fixed-point multiply: exact product, rescaled, not saturated."""
    return rescale(np.multiply(a, b, dtype=np.int64), n)


def relu(z: Raw) -> Raw:
    return np.maximum(z, 0)


# --- tanh ------------------------------------------------------------------------------------


@lru_cache(maxsize=32)
def _tanh_table_cached(n: NumericSpec) -> tuple[int, ...]:
    steps = n.tanh_segments
    r = n.tanh_range
    return tuple(quantize_scalar(math.tanh(-r + k * 2 * r / steps), n) for k in range(steps + 1))


def tanh_table(n: NumericSpec) -> np.ndarray:
    """The n + 1 raw table entries ``t_k = quantize(tanh(-R + k * 2R/n))``."""
    return np.array(_tanh_table_cached(n), dtype=np.int64)


def tanh_pwl(z: Raw, n: NumericSpec) -> Raw:
    """Piecewise-linear tanh of stored pre-activations ``z``.

    With ``shift = log2(segment width in LSBs)``, the segment index is
    ``k = (z + R) >> shift`` and the offset into the segment, rescaled to a
    fraction in [0, 1) with F fractional bits, is ``((z + R) & (2^shift - 1))
    << (F - shift)`` -- both exact.
    """
    table = tanh_table(n)
    shift = n.tanh_index_shift
    r_raw = int(n.tanh_range * (1 << n.frac_bits))
    z = np.asarray(z, dtype=np.int64)
    offset = z + r_raw  # distance from -R in LSBs
    inside = (offset >= 0) & (offset < 2 * r_raw)
    offset_c = np.clip(offset, 0, 2 * r_raw - 1)
    k = offset_c >> shift
    frac = (offset_c & ((1 << shift) - 1)) << (n.frac_bits - shift)
    t_lo = table[k]
    t_hi = table[k + 1]
    y = sat(t_lo + mul(t_hi - t_lo, frac, n), n)
    return np.where(inside, y, np.where(offset < 0, table[0], table[-1]))


def tanh_deriv(y: Raw, n: NumericSpec) -> Raw:
    """tanh'(z) from the stored output y: ``sat(one - mul(y, y))``."""
    return sat(n.one - mul(y, y, n), n)
