"""The arm's Gymnasium environment: API conformance, reproducibility, ids, bad inputs."""

from __future__ import annotations

import tomllib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import arm
from arm import observation

ROOT = Path(__file__).resolve().parent.parent


def test_check_env_passes() -> None:
    env = arm.make_env("A")
    check_env(env, skip_render_check=True)
    env.close()


def test_sizes_are_exported_and_consistent() -> None:
    env = arm.make_env("B")
    obs, _ = env.reset(seed=0)
    assert arm.ACTION_SIZE == 5
    assert obs.shape == (arm.OBS_SIZE,) == env.observation_space.shape
    assert env.action_space.shape == (arm.ACTION_SIZE,)
    assert obs.dtype == np.float32
    assert arm.OBS_SIZE == sum(f.size for f in observation.FIELDS)


def test_observation_size_matches_paper_config() -> None:
    cfg = tomllib.loads((ROOT / "configs" / "paper.toml").read_text(encoding="utf-8"))
    assert cfg["network"]["state_size"] == arm.OBS_SIZE
    assert cfg["network"]["action_size"] == arm.ACTION_SIZE


def test_observations_are_roughly_unit_scale() -> None:
    env = arm.make_env("A")
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(1)
    worst = float(np.max(np.abs(obs)))
    for _ in range(100):
        obs, *_ = env.step(rng.uniform(-1, 1, 5))
        worst = max(worst, float(np.max(np.abs(obs))))
    assert worst < 5.0


def test_observation_decodes_to_physical_state() -> None:
    env = arm.make_env("C")
    obs, _ = env.reset(seed=2)
    o = observation.decode(obs)
    np.testing.assert_allclose(o["cylinder_pos"], env.cylinder_position(), atol=1e-6)
    np.testing.assert_allclose(o["magnet_pos"], env.magnet_position(), atol=1e-6)
    np.testing.assert_allclose(o["target_pos"], env.target_position(), atol=1e-6)


def rollout(env: gym.Env, seed: int, steps: int = 20) -> tuple[list[np.ndarray], list[float]]:
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    observations, rewards = [obs], []
    for _ in range(steps):
        obs, reward, *_ = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
    return observations, rewards


def test_seeded_resets_are_reproducible() -> None:
    a_obs, a_rew = rollout(arm.make_env("D"), seed=7)
    b_obs, b_rew = rollout(arm.make_env("D"), seed=7)
    np.testing.assert_array_equal(np.stack(a_obs), np.stack(b_obs))
    assert a_rew == b_rew


def test_different_seeds_randomise_the_paper_start_a_little() -> None:
    env = arm.make_env("A", distribution="paper")
    starts = [env.reset(seed=s)[0] for s in range(5)]
    cyl = np.stack([observation.decode(o)["cylinder_pos"][:2] for o in starts])
    q = np.stack([observation.decode(o)["joint_pos"] for o in starts])
    assert np.ptp(cyl, axis=0).min() > 0.0
    assert np.abs(cyl - arm.TASKS["A"].start_xy).max() <= 0.0035  # a few mm
    assert np.ptp(q, axis=0).min() > 0.0
    assert np.abs(q).max() <= 0.03  # 0.02 rad noise plus the servo's gravity sag


def test_truncated_at_time_limit_and_info_has_reward_components() -> None:
    env = arm.make_env("E", episode_steps=12)
    env.reset(seed=0)
    for i in range(12):
        _, reward, terminated, truncated, info = env.step(np.zeros(5))
        assert not terminated
        assert truncated == (i == 11)
    for key in ("r1", "r2", "r3", "r4", "eq1", "is_success", "carried"):
        assert key in info
    assert info["is_success"] is False
    assert reward < 0.0


def test_gym_ids_are_registered() -> None:
    env = gym.make("Arm-Relocate-v0", task="C")
    assert env.unwrapped.task.name == "C"
    env.close()
    for name in arm.TASK_NAMES:
        env = gym.make(f"Arm-Relocate{name}-v0")
        assert env.unwrapped.task.name == name
        obs, _ = env.reset(seed=0)
        assert obs.shape == (arm.OBS_SIZE,)
        env.close()


@pytest.mark.parametrize("bad", ["G", "", "task A", 3])
def test_bad_task_names_list_the_allowed_ones(bad: object) -> None:
    with pytest.raises(ValueError, match="allowed tasks are A, B, C, D, E, F"):
        arm.make_env(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="allowed tasks"):
        gym.make("Arm-Relocate-v0", task=bad)


def test_task_names_are_case_insensitive() -> None:
    assert arm.make_env("a").task.name == "A"


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(4), r"shape \(5,\)"),
        (np.zeros(6), r"shape \(5,\)"),
        (np.zeros((1, 5)), r"shape \(5,\)"),
        (np.array([0, 0, np.nan, 0, 0]), "finite"),
        (np.array([0, np.inf, 0, 0, 0]), "finite"),
    ],
)
def test_bad_actions_raise_clear_errors(action: np.ndarray, message: str) -> None:
    env = arm.make_env("A")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)


def test_out_of_range_actions_are_clipped() -> None:
    env_a, env_b = arm.make_env("A"), arm.make_env("A")
    env_a.reset(seed=3)
    env_b.reset(seed=3)
    obs_a, *_ = env_a.step(np.array([5.0, -5.0, 2.0, -2.0, 9.0]))
    obs_b, *_ = env_b.step(np.array([1.0, -1.0, 1.0, -1.0, 1.0]))
    np.testing.assert_array_equal(obs_a, obs_b)


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        arm.make_env("A", render_mode="human")
    with pytest.raises(ValueError, match="control_hz"):
        arm.make_env("A", control_hz=7.0)
    with pytest.raises(ValueError, match="episode_steps"):
        arm.make_env("A", episode_steps=0)


def _carried_obs(obs: np.ndarray) -> bool:
    return bool(obs[observation.SLICES["carried"]][0] > 0)


def test_carried_stage_is_observed_and_dropping_far_from_the_target_clears_it() -> None:
    """The reward's stage flag is in the observation (the MDP is Markovian), and letting the
    cylinder go far from the target ends the carried stage."""
    from arm.scripted import ScriptedController

    env = arm.make_env("A")
    obs, info = env.reset(seed=3)
    assert not _carried_obs(obs) and not info["carried"]
    controller = ScriptedController()
    controller.reset()
    for _ in range(env.episode_steps):
        obs, _, _, _, info = env.step(controller(obs))
        assert _carried_obs(obs) == info["carried"]
        if info["carried"]:
            break
    assert info["carried"] and info["r4"] > 0.05  # lifted, still far from the target
    for _ in range(10):  # magnet off: the cylinder drops and comes to rest where it is
        obs, _, _, _, info = env.step(np.array([0.0, 0.0, 0.0, 0.0, -1.0]))
    assert not info["carried"] and not _carried_obs(obs)
