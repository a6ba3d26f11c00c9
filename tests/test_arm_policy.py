"""Policies for the arm: the scripted controller and DDPG actor checkpoints."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import EntryPoint, EntryPoints
from pathlib import Path

import numpy as np
import pytest

import arm
import arm.policy
from arm.policy import LOADER_GROUP, checkpoint_loaders, load_policy
from arm.scripted import ScriptedController

ROOT = Path(__file__).resolve().parent.parent
DDPG_LOADER = "ddpg.policy:load_actor_policy"


@pytest.fixture(autouse=True)
def ddpg_loader(monkeypatch: pytest.MonkeyPatch) -> None:
    """The DDPG checkpoint loader, registered here while the installed package does not
    declare its entry point (see test_installed_package_declares_the_ddpg_loader)."""
    if "ddpg" not in checkpoint_loaders()[0]:
        from ddpg.policy import load_actor_policy

        monkeypatch.setitem(arm.policy._REGISTERED, "ddpg", load_actor_policy)


def test_scripted_policy() -> None:
    assert isinstance(load_policy("scripted"), ScriptedController)


def test_missing_checkpoint_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="neither 'scripted' nor an existing"):
        load_policy(str(tmp_path / "nope.npz"))


def write_checkpoint(path: Path, state_size: int) -> None:
    from ddpg.nets import init_net
    from ddpg.state import save_state

    design = (ROOT / "configs" / "paper.toml").read_text(encoding="utf-8")
    lines = [
        f"state_size = {state_size}" if line.startswith("state_size") else line
        for line in design.splitlines()
    ]
    actor = init_net((state_size, 108, arm.ACTION_SIZE), np.random.default_rng(0), 0.003)
    state = {"actor": actor, "episode": 0, "design_toml": "\n".join(lines), "task": "A"}
    save_state(path, {**state, "backend": "float"})


def test_ddpg_checkpoint_drives_the_env(tmp_path: Path) -> None:
    path = tmp_path / "ep00000.npz"
    write_checkpoint(path, arm.OBS_SIZE)
    policy = load_policy(str(path))
    env = arm.make_env("A")
    obs, _ = env.reset(seed=0)
    action = np.asarray(policy(obs))
    assert action.shape == (arm.ACTION_SIZE,)
    env.step(action)


def test_checkpoint_for_another_observation_size_is_rejected(tmp_path: Path) -> None:
    path = tmp_path / "ep00000.npz"
    write_checkpoint(path, arm.OBS_SIZE + 2)
    with pytest.raises(ValueError, match=f"this environment has {arm.OBS_SIZE}"):
        load_policy(str(path))


def test_without_a_loader_the_error_says_so(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    path = tmp_path / "ep00000.npz"
    write_checkpoint(path, arm.OBS_SIZE)
    monkeypatch.setattr(arm.policy, "_REGISTERED", {})
    monkeypatch.setattr(arm.policy, "entry_points", lambda group: EntryPoints(()))
    with pytest.raises(NotImplementedError, match="no checkpoint loader is installed"):
        load_policy(str(path))


def test_loader_is_found_through_its_entry_point(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "ep00000.npz"
    write_checkpoint(path, arm.OBS_SIZE)
    ep = EntryPoint(name="ddpg", value=DDPG_LOADER, group=LOADER_GROUP)
    monkeypatch.setattr(arm.policy, "_REGISTERED", {})
    monkeypatch.setattr(arm.policy, "entry_points",
                        lambda group: EntryPoints((ep,) if group == LOADER_GROUP else ()))
    obs, _ = arm.make_env("A").reset(seed=0)
    assert np.asarray(load_policy(str(path))(obs)).shape == (arm.ACTION_SIZE,)


def test_render_cli_with_a_checkpoint(tmp_path: Path) -> None:
    """``python -m arm.render TASK --policy CKPT``, the loader found in installed metadata: a
    distribution declaring the entry point is put on the path (as pyproject.toml declares it)."""
    path = tmp_path / "ep00000.npz"
    write_checkpoint(path, arm.OBS_SIZE)
    dist = tmp_path / "site" / "pechain_test_loader-0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: pechain-test-loader\n"
                                   "Version: 0\n")
    (dist / "entry_points.txt").write_text(f"[{LOADER_GROUP}]\nddpg = {DDPG_LOADER}\n")
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
           "PYTHONPATH": os.pathsep.join([str(dist.parent), str(ROOT)])}
    out = tmp_path / "a.png"
    result = subprocess.run(
        [sys.executable, "-m", "arm.render", "A", "--policy", str(path), "--out", str(out),
         "--width", "160", "--height", "120"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "task A" in result.stdout and out.stat().st_size > 1000


def test_installed_package_declares_the_ddpg_loader() -> None:
    from importlib.metadata import distribution

    eps = distribution("pechain").entry_points.select(group=LOADER_GROUP)
    assert [(ep.name, ep.value) for ep in eps] == [("ddpg", DDPG_LOADER)]
