"""Domain randomisation and the held-out "real arm" (arm.dynamics): off by default,
reproducible from the episode seed, and doing to the model what docs/sim-to-real.md says."""

from __future__ import annotations

import json
from dataclasses import fields

import numpy as np
import pytest
from conftest import ROOT

import ddpg.cli
from arm.dynamics import (
    NOMINAL,
    REAL_PROXY,
    Dynamics,
    DynamicsRanges,
    quantise_joints,
)
from arm.env import ArmRelocateEnv
from ddpg.train import META, TrainConfig, Trainer
from generator.contract.errors import ConfigError


def _rollout(env: ArmRelocateEnv, seed: int, steps: int = 12) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, *_ = env.step(rng.uniform(-1, 1, 5))
        out.append(obs)
    return np.array(out)


def test_off_by_default_and_nominal_draws_nothing():
    """No dynamics, "nominal" and NOMINAL are the model as it is, step for step."""
    a = _rollout(ArmRelocateEnv("B"), seed=3)
    b = _rollout(ArmRelocateEnv("B", dynamics="nominal"), seed=3)
    c = _rollout(ArmRelocateEnv("B", dynamics=NOMINAL), seed=3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    assert ArmRelocateEnv("B").arm == NOMINAL


def test_randomisation_is_reproducible_from_the_seed():
    one = ArmRelocateEnv("C", dynamics="randomized")
    two = ArmRelocateEnv("C", dynamics="randomized")
    np.testing.assert_array_equal(_rollout(one, seed=11), _rollout(two, seed=11))
    assert one.arm == two.arm
    arms = set()
    for seed in range(6):
        one.reset(seed=seed)
        arms.add(one.arm)
    assert len(arms) == 6   # a new arm each episode
    assert NOMINAL not in arms


def test_randomised_episodes_keep_the_nominal_start_draws():
    """The arm is drawn after the start state: the same seed, the same target, and the
    same start but for the arm's start noise."""
    nominal, randomised = ArmRelocateEnv("D"), ArmRelocateEnv("D", dynamics="randomized")
    for seed in range(4):
        nominal.reset(seed=seed)
        randomised.reset(seed=seed)
        np.testing.assert_array_equal(nominal.target_position(), randomised.target_position())
        gap = nominal.start_position() - randomised.start_position()
        assert np.all(np.abs(gap) <= randomised.arm.start_noise + 1e-12)


def test_draws_cover_the_ranges():
    ranges = DynamicsRanges()
    rng = np.random.default_rng(0)
    arms = [ranges.sample(rng) for _ in range(400)]
    for f in fields(Dynamics):
        lo, hi = getattr(ranges, f.name)
        values = np.array([getattr(a, f.name) for a in arms], dtype=float)
        assert values.min() >= lo and values.max() <= hi, f.name
        if hi > lo:
            # the draws reach both ends of the range (whole numbers: every value)
            assert values.min() - lo < 0.1 * (hi - lo) + 1e-12, f.name
            assert hi - values.max() < 0.1 * (hi - lo) + 1e-12, f.name


def test_the_real_proxy_arm_changes_the_model_as_documented():
    nominal, proxy = ArmRelocateEnv("A"), ArmRelocateEnv("A", dynamics="real-proxy")
    nominal.reset(seed=0)
    proxy.reset(seed=0)
    assert proxy.arm == REAL_PROXY
    n, p, ix = nominal.model, proxy.model, proxy.index
    cyl = ix.body_cylinder
    assert p.body_mass[cyl] == pytest.approx(n.body_mass[cyl] * REAL_PROXY.cylinder_mass)
    links = [b for b in range(1, n.nbody) if b != cyl and n.body_mass[b] > 0]
    assert links
    np.testing.assert_allclose(p.body_mass[links], n.body_mass[links] * REAL_PROXY.link_mass)
    magnet = ix.ctrl_magnet
    assert p.actuator_gainprm[magnet, 0] == pytest.approx(
        n.actuator_gainprm[magnet, 0] * REAL_PROXY.magnet_gain)
    np.testing.assert_allclose(p.actuator_gainprm[ix.ctrl_arm, 0],
                               n.actuator_gainprm[ix.ctrl_arm, 0] * REAL_PROXY.servo_kp)
    np.testing.assert_allclose(p.actuator_biasprm[ix.ctrl_arm, 1],
                               n.actuator_biasprm[ix.ctrl_arm, 1] * REAL_PROXY.servo_kp)
    np.testing.assert_allclose(p.dof_damping[ix.qvel_arm],
                               n.dof_damping[ix.qvel_arm] * REAL_PROXY.damping)
    np.testing.assert_allclose(p.geom_friction[:, 0], n.geom_friction[:, 0] * REAL_PROXY.friction)
    # a second episode starts from the nominal values again: draws never compound
    proxy.reset(seed=1)
    assert p.body_mass[cyl] == pytest.approx(n.body_mass[cyl] * REAL_PROXY.cylinder_mass)


def test_latency_deadband_and_the_joint_sensors():
    env = ArmRelocateEnv("A", dynamics=Dynamics(latency=2, deadband=0.1))
    env.reset(seed=0)
    ix = env.index
    env.step(np.array([1.0, 0, 0, 0, 1.0]))
    assert np.all(env.data.ctrl[ix.ctrl_arm] == 0) and env.data.ctrl[ix.ctrl_magnet] == 0
    env.step(np.array([0.05, 0, 0, 0, -1.0]))
    assert np.all(env.data.ctrl[ix.ctrl_arm] == 0)
    env.step(np.zeros(5))   # now the first command, two steps late
    assert env.data.ctrl[ix.ctrl_arm][0] == pytest.approx(ix.max_rate[0])
    assert env.data.ctrl[ix.ctrl_magnet] == 1.0
    env.step(np.zeros(5))   # the second: below the deadband, so the servo does nothing
    assert env.data.ctrl[ix.ctrl_arm][0] == 0.0
    # 10-bit sensors: every observed angle is a code's centre, within half a step
    rng = np.random.default_rng(1)
    q = rng.uniform(ix.joint_range[:, 0], ix.joint_range[:, 1], (50, 4))
    got = quantise_joints(q, ix.joint_range, 10)
    step = (ix.joint_range[:, 1] - ix.joint_range[:, 0]) / 1024
    assert np.all(np.abs(got - q) <= step / 2 + 1e-12)
    assert len(np.unique(quantise_joints(q[:, 0:1].repeat(4, 1), ix.joint_range, 4)[:, 0])) <= 16


@pytest.mark.parametrize(("kwargs", "what"), [
    ({"latency": -1}, "latency"), ({"latency": 1.5}, "latency"), ({"deadband": 1.0}, "deadband"),
    ({"friction": 0.0}, "friction"), ({"obs_noise": float("nan")}, "obs_noise"),
    ({"joint_bits": 2}, "joint_bits"),
])
def test_bad_dynamics_are_clear_errors(kwargs, what):
    with pytest.raises(ValueError, match=what):
        Dynamics(**kwargs)


def test_bad_names_and_ranges_are_clear_errors():
    with pytest.raises(ValueError, match="nominal, randomized, real-proxy"):
        ArmRelocateEnv("A", dynamics="moon")
    with pytest.raises(ValueError, match="low above high"):
        DynamicsRanges(friction=(1.2, 0.8))
    with pytest.raises(ConfigError, match="held out"):
        TrainConfig(dynamics="real-proxy").validate()
    assert TrainConfig().dynamics == "nominal"


def test_train_randomize_trains_on_a_new_arm_each_episode(tmp_path):
    """``python -m ddpg train --randomize`` records dynamics "randomized", its environment
    draws an arm per episode, and the same seed trains the same parameters."""
    argv = ["train", "--task", "A", "--episodes", "3", "--quiet", "--randomize",
            "--design", str(ROOT / "configs" / "arm_small.toml"),
            "--set", "warmup_steps=40", "--set", "demo_episodes=1"]
    assert ddpg.cli.main([*argv, "--run-dir", str(tmp_path / "a")]) == 0
    assert ddpg.cli.main([*argv, "--run-dir", str(tmp_path / "b")]) == 0
    meta = json.loads((tmp_path / "a" / META).read_text())
    assert meta["config"]["dynamics"] == "randomized"
    assert meta["result"]["parameter_sha256"] == \
        json.loads((tmp_path / "b" / META).read_text())["result"]["parameter_sha256"]
    cfg = TrainConfig(**{**meta["config"], "episodes": 3})
    trainer = Trainer(cfg, tmp_path / "a")
    env = trainer.base_env
    env.reset(seed=1)
    first = env.arm
    env.reset(seed=2)
    assert first != env.arm and not first.is_nominal


def test_the_model_s_derived_constants_follow_the_new_masses():
    """A heavier cylinder without mj_setConst left the solver's inverse weights at the
    nominal masses, and the trained policies' episodes on the real-proxy arm went unstable
    (MuJoCo's NaN warnings); the subtree masses and inverse weights must follow."""
    nominal, heavy = ArmRelocateEnv("A"), ArmRelocateEnv("A", dynamics=Dynamics(cylinder_mass=1.5))
    nominal.reset(seed=0)
    heavy.reset(seed=0)
    cyl = heavy.index.body_cylinder
    assert heavy.model.body_subtreemass[cyl] == pytest.approx(
        1.5 * nominal.model.body_subtreemass[cyl])
    assert heavy.model.body_invweight0[cyl, 0] < nominal.model.body_invweight0[cyl, 0]
    # the start pose survives the recomputation: the same joints as the nominal arm's draw
    # up to the servos' settling (the heavy arm's servos hold the same set-points)
    np.testing.assert_array_equal(heavy.data.act[heavy.index.act_arm],
                                  nominal.data.act[nominal.index.act_arm])
