"""Policy transfer: a training checkpoint -> C99 for the arm's microcontroller.

The generated ``policy.c`` implements the actor forward pass of the numeric
contract (``docs/numerics.md``) with int32 values and int64 accumulators, from
the checkpoint's master weights quantised exactly as the training backend did;
the C itself is rendered by :mod:`generator.emit.firmware`.

:func:`check_host_build` (``python -m ddpg export CKPT --out DIR --check``, ``make
firmware``) builds the exported policy and the control loop on the host with gcc against
``firmware/host_board.c`` (host versions of the ``board_*`` hooks), with ``-std=c99 -Wall
-Wextra -pedantic -Werror``, and checks it against the golden model's actor bit for bit.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np

from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.files import atomic_write_bytes, atomic_write_text
from generator.contract.golden import actor_forward
from generator.emit import firmware

from .checkpoint import Checkpoint, load_checkpoint
from .nets import quantize_net

__all__ = ["Checkpoint", "check_host_build", "export", "load_checkpoint", "render_policy"]

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror")
HOST_EXE = "host_check"
CONTROL_ACTIONS = 5  # four servo rates and the magnet (firmware/control_loop.c)


def render_policy(ckpt: Checkpoint) -> dict[str, str]:
    """The generated C files, by name."""
    raw = quantize_net(ckpt.actor, ckpt.spec.numeric)
    described = f"{ckpt.path.name} (task {ckpt.task}, episode {ckpt.episode})"
    return firmware.render_policy(ckpt.spec, raw, described)


def export(checkpoint: str | Path, out_dir: str | Path) -> list[Path]:
    """Write ``policy.h``, ``policy.c`` and ``control_loop.c`` into ``out_dir``, each file
    atomically, once the checkpoint has been checked and every file rendered."""
    ckpt = load_checkpoint(checkpoint)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} exists and is not a directory")
    files = render_policy(ckpt)  # everything rendered before anything is written
    written = [atomic_write_text(out / name, text) for name, text in files.items()]
    written.append(atomic_write_bytes(out / firmware.CONTROL_LOOP, firmware.control_loop()))
    return written


def _gcc() -> str:
    cc = os.environ.get("CC") or "gcc"
    path = shutil.which(cc)
    if path is None:
        raise ConfigError(f"the C compiler {cc!r} is not installed (the host check needs gcc; "
                          "set CC to another C99 compiler)")
    return path


def _run(cmd: list[str], what: str, stdin: str = "") -> str:
    try:
        proc = subprocess.run(cmd, input=stdin, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise ConfigError(f"{what} failed: {err}") from None
    if proc.returncode != 0:
        lines = [t for t in proc.stderr.splitlines() if t.strip()][:8]
        raise ConfigError(f"{what} failed (exit status {proc.returncode})",
                          detail="\n".join(f"  {t}" for t in lines))
    return proc.stdout


def check_host_build(checkpoint: str | Path, out_dir: str | Path, samples: int = 300,
                     seed: int = 0) -> list[str]:
    """Build ``out_dir``'s exported policy (see :func:`export`) with the control loop and
    the host ``board_*`` hooks, and compare it with the golden actor on ``samples``
    realistic and ``samples`` full-range raw observations, and through the control loop on
    ``samples`` float observations. A mismatch or a build error is a ConfigError; returns
    what was checked."""
    ckpt = load_checkpoint(checkpoint)
    spec, n = ckpt.spec, ckpt.spec.numeric
    out = Path(out_dir)
    atomic_write_bytes(out / firmware.HOST_BOARD, firmware.host_board())
    exe = out / HOST_EXE
    sources = [str(out / name) for name in
               ("policy.c", firmware.CONTROL_LOOP, firmware.HOST_BOARD)]
    _run([_gcc(), *CFLAGS, "-o", str(exe), *sources, "-lm"],
         f"compiling {', '.join(sources)} with gcc {' '.join(CFLAGS)}")
    raw_actor = quantize_net(ckpt.actor, n)
    rng = np.random.default_rng(seed)

    # 1. the network on raw values, realistic and over the whole W-bit range
    obs = np.concatenate([
        nx.quantize(rng.normal(0, 1, (samples, spec.state_size)), n),
        rng.integers(n.raw_min, n.raw_max, (samples, spec.state_size), endpoint=True),
    ])
    text = "".join(" ".join(map(str, row)) + "\n" for row in obs.tolist())
    got = np.array([[int(v) for v in line.split()] for line in
                    _run([str(exe), "raw"], f"running {exe} raw", text).splitlines()])
    expected = actor_forward(spec, raw_actor, obs)
    if got.shape != expected.shape or not np.array_equal(got, expected):
        rows = (np.flatnonzero((got != expected).any(axis=1)) if got.shape == expected.shape
                else [])
        raise ConfigError(f"the C policy in {out} differs from the golden actor"
                          + (f" on {len(rows)} of {len(obs)} observations" if len(rows) else
                             f" (output shape {got.shape}, expected {expected.shape})"))

    checked = [f"built {exe} with gcc {' '.join(CFLAGS)} (policy.c, {firmware.CONTROL_LOOP}, "
               f"{firmware.HOST_BOARD})",
               f"bit-exact with the golden actor on {len(obs)} raw observations "
               f"({samples} realistic, {samples} full-range)"]
    if spec.action_size < CONTROL_ACTIONS:
        return [*checked, f"control loop not run: it drives 4 servos and the magnet "
                          f"({CONTROL_ACTIONS} actions), this actor has {spec.action_size}"]

    # 2. the control loop: float observations in, servo rates and magnet out
    floats = rng.normal(0, 1, (samples, spec.state_size)) * rng.choice([0.1, 1, 10], samples)[
        :, None]
    text = "".join(" ".join(float(v).hex() for v in row) + "\n" for row in floats)
    lines = _run([str(exe), "loop"], f"running {exe} loop", text).splitlines()
    raw = actor_forward(spec, raw_actor, nx.quantize(floats, n))
    want = [[float(v) / n.one for v in r[:4]] + [int(r[4] > 0)] for r in raw.tolist()]
    have = [[float.fromhex(v) for v in line.split()[:4]] + [int(line.split()[4])]
            for line in lines]
    if have != want:
        bad = sum(a != b for a, b in zip(have, want, strict=False)) + abs(len(have) - len(want))
        raise ConfigError(f"the control loop in {out} differs from the golden actor on {bad} "
                          f"of {len(want)} ticks")
    return [*checked, f"bit-exact through the control loop (pechain_run and the board_* "
                      f"hooks) on {len(floats)} float observations"]
