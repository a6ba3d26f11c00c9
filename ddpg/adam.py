"""Adam on a list of float64 arrays, updated in place (the host-side optimiser)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Adam:
    lr: float
    beta1: float = 0.9
    beta2: float = 0.999
    eps: float = 1e-8
    max_grad_norm: float | None = None  # clip the global gradient norm before the step
    t: int = 0
    m: list[np.ndarray] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)

    def step(self, params: list[np.ndarray], grads: list[np.ndarray]) -> None:
        if not self.m:
            self.m = [np.zeros_like(p) for p in params]
            self.v = [np.zeros_like(p) for p in params]
        if self.max_grad_norm is not None:
            norm = float(np.sqrt(sum(float(np.sum(g * g)) for g in grads)))
            if norm > self.max_grad_norm:
                grads = [g * (self.max_grad_norm / norm) for g in grads]
        self.t += 1
        for m, v, g in zip(self.m, self.v, grads, strict=True):
            m *= self.beta1
            m += (1.0 - self.beta1) * g
            v *= self.beta2
            v += (1.0 - self.beta2) * g * g
        for p, d in zip(params, self.last_step(), strict=True):
            p -= d

    def last_step(self) -> list[np.ndarray]:
        """The step of the last update, per parameter array (its moments, bias-corrected)."""
        c1 = 1.0 - self.beta1**self.t
        c2 = 1.0 - self.beta2**self.t
        return [self.lr * (m / c1) / (np.sqrt(v / c2) + self.eps)
                for m, v in zip(self.m, self.v, strict=True)]

    def state(self) -> dict[str, object]:
        return {"t": self.t, "m": self.m, "v": self.v}

    def load_state(self, state: dict[str, object]) -> None:
        self.t = int(state["t"])  # type: ignore[arg-type]
        self.m = [np.array(a) for a in state["m"]]  # type: ignore[union-attr]
        self.v = [np.array(a) for a in state["v"]]  # type: ignore[union-attr]
