"""The paper's software reference: the identical DDPG update in PyTorch (CPU).

Same layer sizes as the design, batch from the design, Adam, soft target updates,
and -- like the accelerator's job -- both losses' gradients from one parameter
snapshot before either optimiser steps (so the update is the one ``ddpg/agent.py`` does,
only computed by PyTorch). Needs the optional extra ``pip install torch==2.13.0`` (the CPU
build); :func:`available` says whether it is there.

:class:`TorchAgent` has the interface of ``ddpg.agent.DDPG`` that the ``Trainer`` uses
(``act``, ``update``, ``actor``), so a PyTorch run trains on the same environment, replay
buffer, curriculum and seeds as the ``fixed`` and ``float`` backends: only the learning math
differs.
"""

from __future__ import annotations

import copy

import numpy as np

from ddpg.agent import AgentConfig
from generator.contract.spec import DesignSpec


def available() -> bool:
    try:
        import torch  # noqa: F401
    except ImportError:
        return False
    return True


def version() -> str | None:
    if not available():
        return None
    import torch

    return torch.__version__


def _mlp(sizes: tuple[int, ...], out_tanh: bool, dtype):
    import torch.nn as nn

    layers: list = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    if out_tanh:
        layers.append(nn.Tanh())
    return nn.Sequential(*layers).to(dtype)


def _load(module, net) -> None:
    """Copy a ``ddpg.nets.Net`` (list of (W (out, in), b)) into an ``nn.Sequential`` MLP."""
    import torch

    linears = [m for m in module if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for lin, (w, b) in zip(linears, net, strict=True):
            lin.weight.copy_(torch.as_tensor(w))
            lin.bias.copy_(torch.as_tensor(b))


def _export(module) -> list[tuple[np.ndarray, np.ndarray]]:
    import torch

    return [(m.weight.detach().double().numpy().copy(), m.bias.detach().double().numpy().copy())
            for m in module if isinstance(m, torch.nn.Linear)]


class TorchDDPG:
    """Actor, critic, their targets and two Adams, in PyTorch."""

    def __init__(self, spec: DesignSpec, cfg: AgentConfig | None = None, seed: int = 0,
                 dtype: str = "float32", actor=None, critic=None) -> None:
        import torch

        self.spec = spec
        self.cfg = cfg or AgentConfig()
        self.dtype = getattr(torch, dtype)
        torch.manual_seed(seed)
        self.actor_net = _mlp(spec.actor_sizes, True, self.dtype)
        self.critic_net = _mlp(spec.critic_sizes, False, self.dtype)
        if actor is not None:
            _load(self.actor_net, actor)
        if critic is not None:
            _load(self.critic_net, critic)
        self.actor_t = copy.deepcopy(self.actor_net)
        self.critic_t = copy.deepcopy(self.critic_net)
        for p in (*self.actor_t.parameters(), *self.critic_t.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor_net.parameters(), lr=self.cfg.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic_net.parameters(), lr=self.cfg.critic_lr)

    def tensor(self, x):
        import torch

        return torch.as_tensor(np.asarray(x), dtype=self.dtype)

    def random_batch(self, rng: np.random.Generator):
        b, s, a = self.spec.batch, self.spec.state_size, self.spec.action_size
        t = self.tensor
        return (t(rng.normal(0, 1, (b, s))), t(rng.uniform(-1, 1, (b, a))),
                t(rng.normal(-1, 1, (b, 1))), t(rng.normal(0, 1, (b, s))),
                t((rng.random((b, 1)) < 0.05).astype(float)))

    def targets(self, r, s2, done):
        import torch

        with torch.no_grad():
            q2 = self.critic_t(torch.cat([s2, self.actor_t(s2)], dim=1))
            return r + self.cfg.gamma * (1.0 - done) * q2

    def gradients(self, s, a, y):
        """What one accelerator job computes: critic and actor gradients, one snapshot.
        Returns Q(s, a)."""
        import torch

        self.critic_opt.zero_grad(set_to_none=False)
        q = self.critic_net(torch.cat([s, a], dim=1))
        ((q - y) ** 2).mean().backward()
        critic_grads = [p.grad.clone() for p in self.critic_net.parameters()]
        self.actor_opt.zero_grad(set_to_none=False)
        (-self.critic_net(torch.cat([s, self.actor_net(s)], dim=1)).mean()).backward()
        for p, g in zip(self.critic_net.parameters(), critic_grads, strict=True):
            p.grad.copy_(g)  # the actor pass must not change the critic's gradients
        return q.detach()

    def step(self, s, a, r, s2, done):
        """One full update: TD targets, gradients, two Adam steps, soft target updates."""
        import torch

        y = self.targets(r, s2, done)
        q = self.gradients(s, a, y)
        self.critic_opt.step()
        self.actor_opt.step()
        tau = self.cfg.tau
        with torch.no_grad():
            for net, tgt in ((self.actor_net, self.actor_t), (self.critic_net, self.critic_t)):
                for p, pt in zip(net.parameters(), tgt.parameters(), strict=True):
                    pt.mul_(1.0 - tau).add_(p, alpha=tau)
        return q, y


class TorchAgent:
    """Drop-in for ``ddpg.agent.DDPG`` inside ``ddpg.train.Trainer``: starts from that agent's
    initial networks (same initialisation, same seed), learns with :class:`TorchDDPG`."""

    def __init__(self, numpy_agent, dtype: str = "float32") -> None:
        self.spec = numpy_agent.spec
        self.cfg = numpy_agent.cfg
        self.impl = TorchDDPG(self.spec, self.cfg, dtype=dtype, actor=numpy_agent.actor,
                              critic=numpy_agent.critic)

    @property
    def actor(self):
        """The actor as a ``ddpg.nets.Net`` (float64 arrays), for evaluation."""
        return _export(self.impl.actor_net)

    def act(self, obs: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            out = self.impl.actor_net(self.impl.tensor(obs)[None, :])
        return out[0].double().numpy()

    def update(self, batch) -> dict[str, float]:
        t = self.impl.tensor
        q, y = self.impl.step(t(batch.s), t(batch.a), t(batch.r[:, None]), t(batch.s2),
                              t(batch.done[:, None]))
        return {"q": float(q.mean()), "td": float((q - y).abs().mean())}


def measure(spec: DesignSpec, threads: int, repeats: int = 15, inner: int = 200,
            dtype: str = "float32") -> dict:
    """Seconds per gradient computation and per full update (lists over repeats), at
    ``threads`` intra-op threads."""
    import torch

    from .common import time_per_call

    torch.set_num_threads(threads)
    agent = TorchDDPG(spec, dtype=dtype)
    rng = np.random.default_rng(0)
    s, a, r, s2, done = agent.random_batch(rng)
    y = agent.targets(r, s2, done)
    grad = time_per_call(lambda: agent.gradients(s, a, y), repeats, inner)
    upd = time_per_call(lambda: agent.step(s, a, r, s2, done), repeats, inner)
    return {"threads": threads, "dtype": dtype, "torch": torch.__version__,
            "gradient_s": grad, "update_s": upd}


def callables(spec: DesignSpec, dtype: str = "float32", seed: int = 0):
    """``(gradient, update)``: one gradient computation and one full update of a fresh agent
    on a fixed random minibatch, as zero-argument functions (for interleaved timing)."""
    agent = TorchDDPG(spec, dtype=dtype, seed=seed)
    s, a, r, s2, done = agent.random_batch(np.random.default_rng(seed))
    y = agent.targets(r, s2, done)
    return (lambda: agent.gradients(s, a, y)), (lambda: agent.step(s, a, r, s2, done))
