"""The workload of the DDPG-update benchmarks: a design at another stream width, a replay
buffer of arm transitions, and timed back-to-back updates.

Shared by ``bench/bench_rtl_backend.py`` (the stand-alone script) and :mod:`bench.software`
(``python -m bench``), so both measure the ``rtl`` backend the same way.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ddpg.agent import DDPG, AgentConfig
from ddpg.backends import Backend
from ddpg.replay import ReplayBuffer
from ddpg.train import make_env
from generator.contract.spec import DesignSpec


def with_width(spec: DesignSpec, bits: int) -> DesignSpec:
    """``spec`` with a ``bits``-wide stream, named ``<name>_<bits>`` (unchanged if it has it)."""
    if bits == spec.hardware.stream_bits:
        return spec
    return dataclasses.replace(spec, name=f"{spec.name}_{bits}",
                               hardware=dataclasses.replace(spec.hardware, stream_bits=bits))


def arm_buffer(spec: DesignSpec, steps: int, seed: int = 0) -> ReplayBuffer:
    """Transitions of uniformly random actions on task A."""
    env = make_env("A")
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(steps, spec.state_size, spec.action_size)
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        action = rng.uniform(-1.0, 1.0, spec.action_size)
        obs2, reward, terminated, truncated, _ = env.step(action)
        buf.add(obs, action, reward, obs2, terminated)
        obs = obs2
        if terminated or truncated:
            obs, _ = env.reset(seed=int(rng.integers(1 << 31)))
    return buf


def time_updates(spec: DesignSpec, backend: Backend, buf: ReplayBuffer, updates: int,
                 repeats: int) -> list[float]:
    """Updates per second: ``repeats`` samples of ``updates`` back-to-back updates."""
    agent = DDPG(spec, backend, AgentConfig(), np.random.default_rng(1))
    rng = np.random.default_rng(2)
    for _ in range(3):  # warm-up
        agent.update(buf.sample(spec.batch, rng))
    rates = []
    for _ in range(repeats):
        batches = [buf.sample(spec.batch, rng) for _ in range(updates)]
        start = time.perf_counter()
        for b in batches:
            agent.update(b)
        rates.append(updates / (time.perf_counter() - start))
    return rates
