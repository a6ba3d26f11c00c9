"""Actor and critic parameters: lists of (weights (out, in), bias (out,)) float64 arrays."""

from __future__ import annotations

import numpy as np

from generator.contract import numerics as nx
from generator.contract.kernel import FloatArith, forward
from generator.contract.spec import DesignSpec, NumericSpec

Net = list[tuple[np.ndarray, np.ndarray]]


def init_net(sizes: tuple[int, ...], rng: np.random.Generator, out_scale: float) -> Net:
    """Fan-in uniform hidden layers and a small uniform output layer, as in DDPG's paper."""
    net: Net = []
    for i in range(len(sizes) - 1):
        last = i == len(sizes) - 2
        bound = out_scale if last else 1.0 / np.sqrt(sizes[i])
        w = rng.uniform(-bound, bound, (sizes[i + 1], sizes[i]))
        b = rng.uniform(-bound, bound, sizes[i + 1])
        net.append((w, b))
    return net


def copy_net(net: Net) -> Net:
    return [(w.copy(), b.copy()) for w, b in net]


def quantize_net(net: Net, n: NumericSpec) -> Net:
    """Master weights -> the raw values the kernel receives."""
    return [(nx.quantize(w, n), nx.quantize(b, n)) for w, b in net]


def dequantize_net(net: Net, n: NumericSpec) -> Net:
    return [(nx.to_float(w, n), nx.to_float(b, n)) for w, b in net]


def soft_update(target: Net, source: Net, tau: float) -> None:
    """target <- (1 - tau) target + tau source, in place."""
    for (tw, tb), (sw, sb) in zip(target, source, strict=True):
        tw *= 1.0 - tau
        tw += tau * sw
        tb *= 1.0 - tau
        tb += tau * sb


def float_actor(spec: DesignSpec, actor: Net, s: np.ndarray) -> np.ndarray:
    """Float64 actor forward with the real tanh."""
    return forward(FloatArith(spec.numeric, "exact"), actor, s, out_tanh=True).output


def float_critic(spec: DesignSpec, critic: Net, s: np.ndarray, a: np.ndarray) -> np.ndarray:
    u = np.concatenate([s, a], axis=1)
    return forward(FloatArith(spec.numeric, "exact"), critic, u, out_tanh=False).output[:, 0]
