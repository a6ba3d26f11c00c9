"""The training loop on the real arm: run directory, determinism, resume, transfer to C."""

from __future__ import annotations

import ctypes
import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from test_export import _build

import arm
from ddpg.checkpoint import load_checkpoint
from ddpg.evaluate import evaluate_run
from ddpg.nets import quantize_net
from ddpg.state import load_state
from ddpg.train import TrainConfig, Trainer, make_env, read_metrics
from generator.contract import numerics as nx
from generator.contract.errors import ConfigError
from generator.contract.golden import actor_forward
from generator.contract.spec import load_spec

SHORT = dict(task="A", episodes=12, warmup_steps=150, checkpoint_every=4)


def _final_params(run_dir) -> list[np.ndarray]:
    st = load_state(run_dir / "state.npz")["agent"]
    return [a for net in ("actor", "critic", "actor_t", "critic_t") for layer in st[net]
            for a in layer]


def test_paper_state_size_is_the_arm_observation():
    assert load_spec(ROOT / "configs" / "paper.toml").state_size == arm.OBS_SIZE
    assert make_env("A").observation_space.shape == (arm.OBS_SIZE,)


@pytest.mark.parametrize("backend", ["fixed", "float"])
def test_short_run_writes_its_run_directory(tmp_path, backend):
    run = tmp_path / "run"
    Trainer(TrainConfig(backend=backend, **SHORT), run).train(progress=False)
    rows = read_metrics(run)
    assert [r["episode"] for r in rows] == list(range(12))
    assert rows[-1]["updates"] > 0 and rows[-1]["updates_per_s"] > 0
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == [
        "ep00004.npz", "ep00008.npz", "ep00012.npz"]
    assert (run / "learning_curve.png").stat().st_size > 1000
    meta = json.loads((run / "train.json").read_text())
    assert meta["config"]["backend"] == backend and "[network]" in meta["design_toml"]
    summary = evaluate_run(run, validation_starts=2, test_starts=2)
    assert [c["episode"] for c in summary["checkpoints"]] == [4, 8, 12]
    assert (run / "evaluation.json").exists()


def test_same_seed_same_training(tmp_path):
    for name in ("a", "b"):
        Trainer(TrainConfig(**SHORT), tmp_path / name).train(progress=False)
    pa, pb = _final_params(tmp_path / "a"), _final_params(tmp_path / "b")
    assert all(np.array_equal(x, y) for x, y in zip(pa, pb, strict=True))
    Trainer(TrainConfig(seed=1, **SHORT), tmp_path / "c").train(progress=False)
    pc = _final_params(tmp_path / "c")
    assert not all(np.array_equal(x, y) for x, y in zip(pa, pc, strict=True))


def test_killed_run_resumes_to_the_same_parameters(tmp_path, monkeypatch):
    Trainer(TrainConfig(**SHORT), tmp_path / "straight").train(progress=False)

    original = Trainer.run_episode

    def dies_in_episode_10(self):
        if self.episode == 10:
            raise KeyboardInterrupt  # the process is killed mid-episode
        return original(self)

    monkeypatch.setattr(Trainer, "run_episode", dies_in_episode_10)
    with pytest.raises(KeyboardInterrupt):
        Trainer(TrainConfig(**SHORT), tmp_path / "killed").train(progress=False)
    assert len(read_metrics(tmp_path / "killed")) == 10  # state.npz is from episode 8
    monkeypatch.setattr(Trainer, "run_episode", original)
    Trainer(TrainConfig(**SHORT), tmp_path / "killed").train(progress=False)

    straight, resumed = read_metrics(tmp_path / "straight"), read_metrics(tmp_path / "killed")
    assert [r["episode"] for r in resumed] == list(range(12))  # none lost, none repeated
    assert [r["return"] for r in resumed] == [r["return"] for r in straight]
    pa, pb = _final_params(tmp_path / "straight"), _final_params(tmp_path / "killed")
    assert all(np.array_equal(x, y) for x, y in zip(pa, pb, strict=True))


def test_run_dir_of_another_run_is_refused(tmp_path):
    Trainer(TrainConfig(**{**SHORT, "episodes": 1}), tmp_path / "r").train(progress=False)
    with pytest.raises(ConfigError, match="holds a different run .*seed"):
        Trainer(TrainConfig(**{**SHORT, "episodes": 1, "seed": 9}), tmp_path / "r").prepare()


def test_exported_c_policy_drives_the_arm_like_python(tmp_path):
    """Real-training weights: the C policy is bit-exact on every observation of an episode,
    so the simulated arm follows the same trajectory under either."""
    run = tmp_path / "run"
    Trainer(TrainConfig(**SHORT), run).train(progress=False)
    ckpt_path = run / "checkpoints" / "ep00012.npz"
    ckpt = load_checkpoint(ckpt_path)
    spec, n = ckpt.spec, ckpt.spec.numeric
    lib = _build(tmp_path, ckpt_path)
    raw_actor = quantize_net(ckpt.actor, n)

    class Command(ctypes.Structure):
        _fields_ = [("servo_rate", ctypes.c_double * 4), ("magnet_on", ctypes.c_int),
                    ("action_raw", ctypes.c_int32 * spec.action_size)]

    def c_step(obs):
        cmd = Command()
        buf = np.ascontiguousarray(obs, dtype=np.float64)
        lib.pechain_control_step(buf.ctypes.data_as(ctypes.c_void_p), ctypes.byref(cmd))
        action = np.array(list(cmd.servo_rate) + [1.0 if cmd.magnet_on else -1.0])
        return action, np.array(cmd.action_raw[:])

    def py_step(obs):
        raw = actor_forward(spec, raw_actor, nx.quantize(np.asarray(obs, float)[None], n))[0]
        act = nx.to_float(raw, n)
        m = arm.MAGNET_ACTION
        return np.concatenate([act[:m], [1.0 if raw[m] > 0 else -1.0]]), raw

    trajectories = []
    for step in (c_step, py_step):
        env = make_env("A")
        obs, _ = env.reset(seed=123)
        states, raws = [], []
        for _ in range(50):
            action, raw = step(obs)
            raws.append(raw)
            obs, _, terminated, truncated, _ = env.step(action)
            states.append(obs.copy())
            if terminated or truncated:
                break
        trajectories.append((np.array(states), np.array(raws)))
    (c_states, c_raw), (p_states, p_raw) = trajectories
    assert np.array_equal(c_raw, p_raw)
    assert np.array_equal(c_states, p_states)
    assert len(np.unique(c_raw[:, 0])) > 5  # a live policy, not a constant


@pytest.mark.parametrize(
    "args,message",
    [
        (["--task", "Z"], "invalid choice: 'Z'"),
        (["--backend", "gpu"], "invalid choice: 'gpu'"),
        (["--episodes", "0"], "argument --episodes: '0' is not a whole number >= 1"),
        (["--set", "episodes=0"], "'episodes' must be a whole number >= 1"),
        (["--design", "nope.toml"], "config file not found: nope.toml"),
        (["--set", "colour=red"], "expected NAME=VALUE with NAME one of: task, backend"),
        (["--set", "actor_lr=fast"], "'fast' is not a valid actor_lr"),
    ],
)
def test_train_cli_errors(tmp_path, args, message):
    proc = subprocess.run([sys.executable, "-m", "ddpg", "train", "--quiet", "--run-dir",
                           str(tmp_path / "r"), *args], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_guided_prefixes_and_binary_magnet_in_the_buffer(tmp_path):
    """The curriculum's scripted prefixes are drawn from the episode seed (same run, same
    prefixes) and the buffer stores the magnet command as executed: exactly -1 or +1."""
    cfg = TrainConfig(**{**SHORT, "guide_start": 1.0, "guide_end": 1.0, "demo_episodes": 2})
    trainer = Trainer(cfg, tmp_path / "g")
    trainer.train(progress=False)
    guided = [r["guided"] for r in read_metrics(tmp_path / "g")]
    assert all(1 <= g <= cfg.guide_max_steps for g in guided) and len(set(guided)) > 1
    magnet = trainer.buffer.a[: trainer.buffer.size, arm.MAGNET_ACTION]
    assert set(np.unique(magnet)) <= {-1.0, 1.0}
    assert Trainer(cfg, tmp_path / "h").guide_steps() == guided[0]  # episode 0, again


def test_reward_scale_scales_what_the_agent_learns_from_and_nothing_else(tmp_path):
    # inside the warm-up (no update yet) the two runs act alike, so their buffers hold the
    # same transitions with the rewards scaled; the returns reported are the environment's
    cfg = dict(task="A", episodes=3, warmup_steps=10_000, demo_episodes=1, checkpoint_every=3)
    runs = {}
    for scale in (1.0, 0.125):
        t = Trainer(TrainConfig(**cfg, reward_scale=scale), tmp_path / f"s{scale}")
        t.train(progress=False)
        runs[scale] = (load_state(tmp_path / f"s{scale}" / "state.npz")["buffer"],
                       [m["return"] for m in read_metrics(tmp_path / f"s{scale}")])
    (full, ret_full), (scaled, ret_scaled) = runs[1.0], runs[0.125]
    assert np.array_equal(full["s"], scaled["s"]) and np.array_equal(full["a"], scaled["a"])
    assert np.any(full["r"] != 0)
    assert np.array_equal(scaled["r"], full["r"] * 0.125)
    assert ret_full == ret_scaled
    with pytest.raises(ConfigError, match="reward_scale"):
        TrainConfig(reward_scale=0.0).validate()
