"""DDPG, top to bottom: networks, targets, one kernel call per update, Adam, soft updates.

The update differs from textbook DDPG in one deliberate way, the kernel semantics:
both the critic's and the actor's gradients come from one parameter snapshot (one
accelerator job), and only then are both networks stepped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from generator.contract.spec import DesignSpec

from .adam import Adam
from .nets import Net, copy_net, init_net, soft_update
from .replay import Batch


@dataclass(frozen=True)
class AgentConfig:
    gamma: float = 0.95
    tau: float = 0.005
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    max_grad_norm: float | None = None  # host-side clipping of each network's gradient
    out_scale: float = 3e-3  # initial output-layer weights in +-out_scale


def _params(net: Net) -> list[np.ndarray]:
    return [a for layer in net for a in layer]


class DDPG:
    def __init__(self, spec: DesignSpec, backend, cfg: AgentConfig, rng: np.random.Generator):
        self.spec, self.backend, self.cfg = spec, backend, cfg
        self.actor = init_net(spec.actor_sizes, rng, cfg.out_scale)
        self.critic = init_net(spec.critic_sizes, rng, cfg.out_scale)
        self.actor_t, self.critic_t = copy_net(self.actor), copy_net(self.critic)
        self.actor_opt = Adam(cfg.actor_lr, max_grad_norm=cfg.max_grad_norm)
        self.critic_opt = Adam(cfg.critic_lr, max_grad_norm=cfg.max_grad_norm)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic policy mu(obs) as the backend computes it."""
        return self.backend.act(self.actor, np.asarray(obs, dtype=np.float64)[None, :])[0]

    def update(self, batch: Batch) -> dict[str, float]:
        g = self.backend.compute(self.actor, self.critic, self.actor_t, self.critic_t, batch,
                                 self.cfg.gamma)
        self.critic_opt.step(_params(self.critic), _params(g.critic))
        self.actor_opt.step(_params(self.actor), _params(g.actor))
        soft_update(self.critic_t, self.critic, self.cfg.tau)
        soft_update(self.actor_t, self.actor, self.cfg.tau)
        return {"q": float(np.mean(g.q)), "td": float(np.mean(np.abs(g.q - g.y)))}

    # --- state, for checkpoints and resuming ---------------------------------------------

    def state(self) -> dict[str, object]:
        return {
            "actor": self.actor, "critic": self.critic,
            "actor_t": self.actor_t, "critic_t": self.critic_t,
            "actor_opt": self.actor_opt.state(), "critic_opt": self.critic_opt.state(),
        }

    def load_state(self, state: dict[str, object]) -> None:
        self.actor = _net(state["actor"])
        self.critic = _net(state["critic"])
        self.actor_t = _net(state["actor_t"])
        self.critic_t = _net(state["critic_t"])
        self.actor_opt.load_state(state["actor_opt"])  # type: ignore[arg-type]
        self.critic_opt.load_state(state["critic_opt"])  # type: ignore[arg-type]


def _net(layers) -> Net:
    return [(np.array(w, dtype=np.float64), np.array(b, dtype=np.float64)) for w, b in layers]
