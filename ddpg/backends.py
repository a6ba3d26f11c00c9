"""Gradient backends: who computes one DDPG update's gradients.

- ``float``: the float64 reference on the master weights (real tanh, no rounding);
- ``fixed``: the bit-exact golden model on the master weights quantised to the
  design's Q format, with TD targets from the golden forward pass;
- ``rtl``: the same jobs as ``fixed``, run by the generated RTL in Verilator through a
  compiled streaming harness (:mod:`cosim.harness`): bit-identical to ``fixed``.

Every backend returns float gradients for the host's Adam, so the training loop is
the same for all three. :class:`Backend` is what the agent needs from one; :data:`BACKENDS`
is the one table of them by name (``TrainConfig`` and the CLI take their names from it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.golden import actor_forward, critic_forward, golden
from generator.contract.kernel import FloatArith, gradient_job
from generator.contract.layout import Job, grad_key
from generator.contract.spec import DesignSpec

from .nets import Net, dequantize_net, float_actor, float_critic, quantize_net
from .replay import Batch


@dataclass
class Gradients:
    actor: Net
    critic: Net
    q: np.ndarray  # the critic's Q(s, a) on the minibatch, float
    y: np.ndarray  # the TD targets used, float


class Backend(Protocol):
    """A gradient backend: the policy as it computes it, and one update's gradients."""

    name: str
    spec: DesignSpec

    def act(self, actor: Net, s: np.ndarray) -> np.ndarray:
        """The deterministic policy ``mu(s)`` for a batch of observations."""
        ...

    def compute(self, actor: Net, critic: Net, actor_t: Net, critic_t: Net, batch: Batch,
                gamma: float) -> Gradients:
        """The gradients of one DDPG update (TD targets from the target networks)."""
        ...


class FloatBackend:
    """float64 everywhere: the precision reference."""

    name = "float"

    def __init__(self, spec: DesignSpec) -> None:
        self.spec = spec
        self.arith = FloatArith(spec.numeric, "exact")

    def act(self, actor: Net, s: np.ndarray) -> np.ndarray:
        return float_actor(self.spec, actor, s)

    def compute(self, actor: Net, critic: Net, actor_t: Net, critic_t: Net, batch: Batch,
                gamma: float) -> Gradients:
        q2 = float_critic(self.spec, critic_t, batch.s2, float_actor(self.spec, actor_t, batch.s2))
        y = batch.r + gamma * (1.0 - batch.done) * q2
        res = gradient_job(self.arith, actor, critic, batch.s, batch.a, y)
        return Gradients(res.actor_grads, res.critic_grads, res.q, y)


class FixedBackend:
    """The golden model: what the FPGA computes, bit for bit."""

    name = "fixed"

    def __init__(self, spec: DesignSpec) -> None:
        self.spec = spec
        self.n = spec.numeric

    def act(self, actor: Net, s: np.ndarray) -> np.ndarray:
        """The fixed-point policy (the one the robot's controller runs)."""
        raw = actor_forward(self.spec, quantize_net(actor, self.n), nx.quantize(s, self.n))
        return nx.to_float(raw, self.n)

    def targets(self, actor_t: Net, critic_t: Net, batch: Batch, gamma: float) -> np.ndarray:
        """Raw TD targets ``y = sat(r + mul(gamma * (1 - done), Q'(s', mu'(s'))))``."""
        n = self.n
        s2 = nx.quantize(batch.s2, n)
        at, ct = quantize_net(actor_t, n), quantize_net(critic_t, n)
        q2 = critic_forward(self.spec, ct, s2, actor_forward(self.spec, at, s2))
        discount = np.where(batch.done > 0, 0, nx.quantize_scalar(gamma, n))
        return nx.sat(nx.quantize(batch.r, n) + nx.mul(discount, q2, n), n)

    def run_job(self, job: Job) -> dict[str, np.ndarray]:
        return golden(self.spec, job)

    def compute(self, actor: Net, critic: Net, actor_t: Net, critic_t: Net, batch: Batch,
                gamma: float) -> Gradients:
        n = self.n
        y = self.targets(actor_t, critic_t, batch, gamma)
        job = Job(quantize_net(actor, n), quantize_net(critic, n), nx.quantize(batch.s, n),
                  nx.quantize(batch.a, n), y)
        out = self.run_job(job)
        return Gradients(
            actor=dequantize_net(_grads(out, "actor", len(actor)), n),
            critic=dequantize_net(_grads(out, "critic", len(critic)), n),
            q=nx.to_float(out["q"], n),
            y=nx.to_float(y, n),
        )


class RtlBackend(FixedBackend):
    """The generated design itself: every gradient job goes through its RTL in Verilator.

    The host side (targets from the golden forward pass, the quantised snapshot, float
    gradients for Adam) is :class:`FixedBackend`'s; only the job runs elsewhere. The
    design is generated from the spec and its harness built once (both cached under
    ``build/rtl/``), then one harness process serves every job of the run.
    """

    name = "rtl"

    def __init__(self, spec: DesignSpec, harness=None) -> None:
        super().__init__(spec)
        if harness is None:
            from cosim.harness import open_harness

            harness = open_harness(spec)
        self.harness = harness

    def run_job(self, job: Job) -> dict[str, np.ndarray]:
        return self.harness.outputs(job)

    def close(self) -> None:
        self.harness.close()


def _grads(out: dict[str, np.ndarray], net: str, depth: int) -> Net:
    return [(out[grad_key(net, "w", i)], out[grad_key(net, "b", i)]) for i in range(depth)]


BACKENDS: dict[str, Callable[[DesignSpec], Backend]] = {
    FloatBackend.name: FloatBackend,
    FixedBackend.name: FixedBackend,
    RtlBackend.name: RtlBackend,
}
BACKEND_NAMES: tuple[str, ...] = tuple(BACKENDS)


def check_backend(name: str) -> None:
    """A :class:`ConfigError` unless ``name`` is one of :data:`BACKENDS`."""
    if name not in BACKENDS:
        raise ConfigError(f"unknown backend {name!r}; choose one of: {', '.join(BACKENDS)}")


def make_backend(name: str, spec: DesignSpec) -> Backend:
    """The backend called ``name``; an unknown name is a :class:`ConfigError`."""
    check_backend(name)
    return BACKENDS[name](spec)
