"""Shared fixtures and helpers: specs built in memory from small TOML dictionaries, the
repository's paths and configs, ``python ...`` in a subprocess, the command-line error check."""

from __future__ import annotations

import copy
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from generator.contract.spec import DesignSpec, build_spec

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper.toml"
#: The names of every config file (configs/<name>.toml).
CONFIGS = sorted(p.stem for p in (ROOT / "configs").glob("*.toml"))

BASE: dict[str, Any] = {
    "name": "tiny",
    "network": {
        "state_size": 3,
        "action_size": 2,
        "batch": 4,
        "actor_hidden": [5],
        "critic_hidden": [4],
    },
    "numeric": {"int_bits": 8, "frac_bits": 24},
}


def make_spec(**overrides: Any) -> DesignSpec:
    """A small valid spec; ``network_batch=2`` style keys override ``section.key``."""
    raw = copy.deepcopy(BASE)
    for key, value in overrides.items():
        section, _, name = key.partition("_")
        raw.setdefault(section, {})[name] = value
    return build_spec(raw)


@pytest.fixture
def tiny_spec() -> DesignSpec:
    return make_spec()


def run_python(*args: str, timeout: float | None = None,
               **kw: Any) -> subprocess.CompletedProcess[str]:
    """``python ARGS`` with this interpreter, in the repository root, output captured as text
    (``run_python("-m", "generator", "generate", ...)``)."""
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout, **kw)


def assert_cli_error(proc: subprocess.CompletedProcess[str], message: str) -> None:
    """A command line's error: exit status 2, ``message`` on stderr, and no traceback."""
    assert proc.returncode == 2, proc.stderr[-3000:]
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr


def require_iverilog() -> None:
    """Icarus Verilog is a requirement of the suite: fail, never skip, when it is missing."""
    if shutil.which("iverilog") is None:
        pytest.fail("iverilog is missing: run 'make tools' (CI installs it)")
