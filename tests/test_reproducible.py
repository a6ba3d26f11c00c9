"""Training is reproducible across installations of the locked versions (requirements.lock).

A short fixed-backend run (demonstrations, guided prefixes, about a thousand golden-model
updates) must end with the committed parameter hash. Any change that moves training --
the env, the reward, the start distributions, the loop, a default, or a locked MuJoCo or
numpy -- changes the hash, so a divergence is caught in the commit that introduces it.
"""

from __future__ import annotations

import json
import re

import pytest
from conftest import ROOT

from ddpg.provenance import RECORDED_PACKAGES, environment_record, single_threaded
from ddpg.train import TrainConfig, Trainer

#: Task A, fixed backend, seed 0, the settings of SHORT_RUN, with requirements.lock installed.
EXPECTED_SHA256 = "8e7a2aca1c9685f3ae6299fa4d1e68839aaf2c91287eca701ef08df699ebbd45"
SHORT_RUN = TrainConfig(task="A", backend="fixed", episodes=30, seed=0, warmup_steps=500,
                        checkpoint_every=30)


def _locked_versions() -> dict[str, str]:
    text = (ROOT / "requirements.lock").read_text(encoding="utf-8")
    pins = re.findall(r"^([A-Za-z0-9_.-]+)==(\S+)$", text, flags=re.M)
    return {name.lower().replace("_", "-"): version for name, version in pins}


def _how_to_update(got: str) -> str:
    locked = _locked_versions()
    installed = environment_record()["packages"]
    off = [f"{name} {installed[name]} installed, {locked.get(name)} locked"
           for name in RECORDED_PACKAGES if installed[name] != locked.get(name)]
    cause = ("this installation differs from requirements.lock (" + "; ".join(off) +
             "): install it with make (pip install -c requirements.lock -e '.[dev]')"
             if off else "the installation matches requirements.lock, so the code changed "
             "what training computes")
    return (f"the short run's parameters hash to {got}, expected {EXPECTED_SHA256}: {cause}. "
            "If the change is intended (env, reward, distributions, training loop or a "
            "default changed, or the lock was upgraded with make lock), set EXPECTED_SHA256 "
            "in tests/test_reproducible.py to the new value and say why in the commit; the "
            "documented results (docs/training.md) were made before it")


def test_short_fixed_run_ends_with_the_committed_parameter_hash(tmp_path):
    run = tmp_path / "run"
    trainer = Trainer(SHORT_RUN, run)
    trainer.train(progress=False)
    assert trainer.updates > 500  # the hash covers real updates, not just the initial nets
    got = trainer.parameter_hash()
    meta = json.loads((run / "train.json").read_text())
    assert meta["result"]["parameter_sha256"] == got
    assert meta["environment"]["packages"]["mujoco"] == environment_record()["packages"][
        "mujoco"]
    assert all(lib["num_threads"] == 1 for lib in meta["environment"]["blas"])
    if got != EXPECTED_SHA256:
        pytest.fail(_how_to_update(got))


def test_a_different_seed_gives_a_different_hash(tmp_path):
    """The hash is sensitive to what training did (so the test above can fail): two seeds,
    a few updates each."""
    hashes = set()
    for seed in (0, 1):
        cfg = TrainConfig(task="A", backend="fixed", episodes=3, seed=seed, warmup_steps=50,
                          demo_episodes=1, checkpoint_every=3)
        trainer = Trainer(cfg, tmp_path / f"s{seed}")
        trainer.train(progress=False)
        assert trainer.updates > 0
        hashes.add(trainer.parameter_hash())
    assert len(hashes) == 2


def test_a_run_resumed_in_another_installation_says_so(tmp_path, capsys):
    cfg = TrainConfig(task="A", backend="fixed", episodes=2, seed=0, warmup_steps=20,
                      demo_episodes=0, checkpoint_every=1)
    run = tmp_path / "run"
    Trainer(cfg, run).train(progress=False)
    meta = json.loads((run / "train.json").read_text())
    first = meta["environment"]
    first["packages"]["mujoco"] = "0.0.1"  # as if trained with another MuJoCo
    (run / "train.json").write_text(json.dumps(meta))
    capsys.readouterr()
    Trainer(TrainConfig(**{**cfg.__dict__, "episodes": 3}), run).train(progress=False)
    assert "resuming a run that started in another installation (differs in: packages)" in \
        capsys.readouterr().err
    meta = json.loads((run / "train.json").read_text())
    assert meta["environment"] == first
    with single_threaded():  # (as training records it)
        assert meta["resumed_environments"] == [environment_record()]
    assert meta["result"]["episodes"] == 3
