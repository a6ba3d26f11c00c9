"""Shared fixtures: specs built in memory from small TOML dictionaries."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from generator.contract.spec import DesignSpec, build_spec

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper.toml"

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
