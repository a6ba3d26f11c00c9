"""Random gradient jobs: realistic DDPG magnitudes, or the whole raw range."""

from __future__ import annotations

import numpy as np

from . import numerics as nx
from .layout import Job, input_shapes
from .spec import DesignSpec


def _realistic(spec: DesignSpec, key: str, shape: tuple[int, ...], rng: np.random.Generator):
    """Float values with the magnitudes a DDPG minibatch and its networks have."""
    if key in ("s",):
        return np.clip(rng.normal(0.0, 1.0, shape), -4.0, 4.0)  # observations scaled to ~unit
    if key == "a":
        return rng.uniform(-1.0, 1.0, shape)  # tanh-bounded actions
    if key == "y":
        return rng.normal(-1.0, 2.0, shape)  # TD targets of small negative rewards
    net, param = key.split(".")
    layer = int(param[1:])
    sizes = spec.actor_sizes if net == "actor" else spec.critic_sizes
    bound = 1.0 / np.sqrt(sizes[layer])  # the usual fan-in uniform initialisation
    return rng.uniform(-bound, bound, shape)


def make_job(spec: DesignSpec, seed: int, full_range: bool = False) -> Job:
    """A valid raw job. ``full_range`` draws raw values over the whole W-bit range,
    one in eight of them pinned to the extremes, so that saturation is exercised."""
    rng = np.random.default_rng(seed)
    n = spec.numeric
    arrays: dict[str, np.ndarray] = {}
    for key, shape in input_shapes(spec).items():
        if full_range:
            raw = rng.integers(n.raw_min, n.raw_max, size=shape, endpoint=True, dtype=np.int64)
            extremes = rng.choice(np.array([n.raw_min, n.raw_max]), size=shape)
            raw = np.where(rng.random(shape) < 0.125, extremes, raw)
        else:
            raw = nx.quantize(_realistic(spec, key, shape, rng), n)
        arrays[key] = raw.astype(np.int64)
    return Job.from_arrays(arrays, spec)
