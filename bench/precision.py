"""What a number format does to DDPG's arithmetic, measured on real training data.

The precision sweep (docs/precision.md) says *whether* a format learns; this says *what
breaks* when it does not. It takes one trained run (its final ``state.npz``: the networks,
their targets, Adam's moments and the replay buffer of the whole run) and, for each design
config given, draws the same minibatches from that buffer and computes one update's
gradients twice -- the fixed backend (the bit-exact golden model in the config's format)
and the float64 reference on the same master weights -- then measures:

* saturation: the share of inputs (s, a, r), parameters and TD targets at the format's
  limits after quantisation;
* underflow: the share of non-zero parameters that quantise to 0, and of gradient entries
  the float reference has non-zero but the fixed backend gives as exactly 0;
* the gradients' error: relative L2 error and cosine against the float reference, per
  network;
* the step size against the format's resolution: the Adam step of the run's last update
  (median over parameters) in LSBs of the format.

``--reward-scale S`` measures the same state as if it had been trained with the rewards
scaled by S (``ddpg train --set reward_scale=S``): the buffer's rewards and the critics'
output layers (so Q and the TD targets) are multiplied by S, which is exact for a linear
output layer; the Adam steps are left as the run had them.

    python -m bench.precision RUN_DIR CONFIG [CONFIG ...] [--batches 200]
                              [--reward-scale S] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ddpg.adam import Adam
from ddpg.backends import FixedBackend, FloatBackend
from ddpg.replay import Batch
from ddpg.state import load_state
from ddpg.train import META, saved_config
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_text
from generator.contract.spec import DesignSpec, load_spec


@dataclass(frozen=True)
class FormatNumerics:
    label: str
    width: int
    sat_inputs: float  # share of s, a, r values at the limits
    sat_params: float
    sat_targets: float
    zero_params: float  # share of non-zero parameters quantised to 0
    grad_err: dict[str, float]  # relative L2 error against float, per network
    grad_cos: dict[str, float]
    grad_underflow: dict[str, float]  # share of float-non-zero entries that are 0
    step_lsb: dict[str, float]  # median Adam step in LSBs of the format


def _flat(net) -> np.ndarray:
    return np.concatenate([a.ravel() for layer in net for a in layer])


def _sizes(net) -> tuple[int, ...]:
    return (net[0][0].shape[1], *(w.shape[0] for w, _ in net))


def _at_limits(x: np.ndarray, spec: DesignSpec) -> float:
    q = nx.quantize(np.asarray(x, dtype=float), spec.numeric)
    return float(np.mean((q == spec.numeric.raw_max) | (q == spec.numeric.raw_min)))


def _adam_step(opt: dict, lr: float) -> np.ndarray:
    """|step| of each parameter in the run's last update (its Adam's stored moments)."""
    adam = Adam(lr)
    adam.load_state(opt)
    return np.abs(np.concatenate([d.ravel() for d in adam.last_step()]))


def run_settings(run: Path) -> dict:
    """The run's recorded training settings (``train.json``), those it predates at the
    values it had: the discount and the learning rates its update used."""
    path = run / META
    try:
        return saved_config(json.loads(path.read_text(encoding="utf-8"))["config"])
    except FileNotFoundError:
        raise ConfigError(f"run settings not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{path} is damaged ({type(err).__name__}: {err})") from None


def scaled(state: dict, scale: float) -> dict:
    """``state`` as trained with the rewards times ``scale``: the rewards and the critics'
    output layers scaled (Q is linear in its output layer)."""
    ag = dict(state["agent"])
    for k in ("critic", "critic_t"):
        net = [tuple(a.copy() for a in layer) for layer in ag[k]]
        w, b = net[-1]
        net[-1] = (w * scale, b * scale)
        ag[k] = net
    return {**state, "agent": ag, "buffer": {**state["buffer"], "r": state["buffer"]["r"] * scale}}


def measure(state: dict, spec: DesignSpec, batches: int, settings: dict,
            seed: int = 0) -> FormatNumerics:
    """``settings``: the run's (:func:`run_settings`): its gamma and learning rates."""
    gamma = float(settings["gamma"])
    ag, buf = state["agent"], state["buffer"]
    nets = {k: ag[k] for k in ("actor", "critic", "actor_t", "critic_t")}
    size = len(buf["r"])
    rng = np.random.default_rng(seed)
    fixed, ref = FixedBackend(spec), FloatBackend(spec)
    lsb = 2.0 ** -spec.numeric.frac_bits
    params = np.concatenate([_flat(nets[k]) for k in nets])
    err: dict[str, list[float]] = {"actor": [], "critic": []}
    cos: dict[str, list[float]] = {"actor": [], "critic": []}
    under: dict[str, list[float]] = {"actor": [], "critic": []}
    sat_in, sat_y = [], []
    for _ in range(batches):
        idx = rng.integers(0, size, size=spec.batch)
        b = Batch(buf["s"][idx], buf["a"][idx], buf["r"][idx], buf["s2"][idx], buf["done"][idx])
        g = fixed.compute(nets["actor"], nets["critic"], nets["actor_t"], nets["critic_t"], b,
                          gamma)
        f = ref.compute(nets["actor"], nets["critic"], nets["actor_t"], nets["critic_t"], b,
                        gamma)
        for name in ("actor", "critic"):
            gx, gf = _flat(getattr(g, name)), _flat(getattr(f, name))
            norm = np.linalg.norm(gf)
            if norm > 0:
                err[name].append(float(np.linalg.norm(gx - gf) / norm))
                cos[name].append(float(gx @ gf / (np.linalg.norm(gx) * norm + 1e-300)))
            nz = np.abs(gf) >= lsb / 2 ** 20  # float entries that are really non-zero
            if nz.any():
                under[name].append(float(np.mean(gx[nz] == 0)))
        sat_in.append(np.mean([_at_limits(b.s, spec), _at_limits(b.a, spec),
                               _at_limits(b.r, spec)]))
        sat_y.append(float(np.mean(np.abs(g.y) >= spec.numeric.raw_max * lsb)))
    nonzero = params[params != 0]
    steps = {"actor": _adam_step(ag["actor_opt"], float(settings["actor_lr"])),
             "critic": _adam_step(ag["critic_opt"], float(settings["critic_lr"]))}
    n = spec.numeric
    return FormatNumerics(
        label=f"Q{n.int_bits}.{n.frac_bits}" + ("" if n.rounding == "floor" else f" {n.rounding}"),
        width=n.width,
        sat_inputs=float(np.mean(sat_in)), sat_params=_at_limits(params, spec),
        sat_targets=float(np.mean(sat_y)),
        zero_params=float(np.mean(nx.quantize(nonzero, n) == 0)),
        grad_err={k: float(np.median(v)) for k, v in err.items()},
        grad_cos={k: float(np.median(v)) for k, v in cos.items()},
        grad_underflow={k: float(np.mean(v)) for k, v in under.items()},
        step_lsb={k: float(np.median(v) / lsb) for k, v in steps.items()})


def table(rows: list[FormatNumerics], run: str, batches: int, scale: float = 1.0) -> str:
    as_if = "" if scale == 1.0 else f", as if trained with reward_scale = {scale:g}"
    lines = [
        f"Measured on the final state of `{run}` ({batches} minibatches from its replay "
        f"buffer, the same for every format{as_if}):",
        "",
        "| format | bits | s, a, r saturated | parameters saturated | TD targets saturated "
        "| non-zero parameters that quantise to 0 | gradient error vs float (actor / critic, "
        "median rel. L2) | cosine (actor / critic) | float-non-zero gradients given as 0 "
        "(actor / critic) | Adam step in LSBs (actor / critic, median) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.label} | {r.width} | {r.sat_inputs:.2%} | {r.sat_params:.2%} "
            f"| {r.sat_targets:.2%} | {r.zero_params:.1%} "
            f"| {r.grad_err['actor']:.3g} / {r.grad_err['critic']:.3g} "
            f"| {r.grad_cos['actor']:.4f} / {r.grad_cos['critic']:.4f} "
            f"| {r.grad_underflow['actor']:.1%} / {r.grad_underflow['critic']:.1%} "
            f"| {r.step_lsb['actor']:.3g} / {r.step_lsb['critic']:.3g} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.precision", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run", help="a trained run directory (its state.npz)")
    p.add_argument("configs", nargs="+", help="design configs, one format each")
    p.add_argument("--batches", type=int, default=200)
    p.add_argument("--reward-scale", type=float, default=1.0,
                   help="measure as if trained with the rewards scaled by this (default 1)")
    p.add_argument("--out", help="write the table here too")
    args = p.parse_args(argv)
    try:
        if args.batches < 1:
            raise ConfigError(f"--batches must be >= 1, got {args.batches}")
        if not (args.reward_scale > 0 and np.isfinite(args.reward_scale)):
            raise ConfigError(f"--reward-scale must be a finite number > 0, got "
                              f"{args.reward_scale:g}")
        state = load_state(Path(args.run) / "state.npz", "run state")
        settings = run_settings(Path(args.run))
        if args.reward_scale != 1.0:
            state = scaled(state, args.reward_scale)
        rows = []
        for c in args.configs:
            spec = load_spec(c)
            if spec.actor_sizes != _sizes(state["agent"]["actor"]) or \
                    spec.critic_sizes != _sizes(state["agent"]["critic"]):
                raise ConfigError(f"{c}: its networks do not have the run's shapes")
            rows.append(measure(state, spec, args.batches, settings))
            print(f"[precision] {rows[-1].label} measured", file=sys.stderr, flush=True)
        text = table(rows, args.run, args.batches, args.reward_scale)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(text, end="")
    if args.out:
        atomic_write_text(Path(args.out), text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
