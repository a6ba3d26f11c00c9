"""The goal-conditioned variant: Gymnasium's checker, the Dict spaces, and a reward that is a
function of the observed goals alone (recomputed from stored observations, one by one and
vectorised, for the sparse and the dense reward)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings
from hypothesis import strategies as st

import arm
from arm.goal import GOAL_SIZE, GOAL_SLICES, goal_reward, goal_success
from arm.reward import RewardInputs, RewardWeights, compute_reward, staged_reward_batch
from arm.scripted import ScriptedController

REWARD_TYPES = ("sparse", "dense")


@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_check_env_passes_on_the_goal_variant(reward_type: str) -> None:
    env = arm.make_env("C", goal_conditioned=True, reward_type=reward_type)
    check_env(env, skip_render_check=True)
    env.close()


def test_check_env_passes_on_the_flat_variant() -> None:
    env = arm.make_env("C")
    check_env(env, skip_render_check=True)
    env.close()


# make sb3 installs the pinned Stable-Baselines3 (and CPU torch) and runs these; make test
# leaves them out (marker sb3), so they fail rather than skip where SB3 is missing.
@pytest.mark.sb3
@pytest.mark.parametrize("goal_conditioned", [False, True])
def test_stable_baselines3_check_env(goal_conditioned: bool) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = arm.make_env("A", goal_conditioned=goal_conditioned)
    sb3_check_env(env, skip_render_check=True)
    env.close()


def test_ids_and_spaces() -> None:
    for task in arm.TASK_NAMES:
        for reward_type in REWARD_TYPES:
            env = gym.make(arm.goal_task_id(task, reward_type))
            assert env.unwrapped.task.name == task
            assert env.unwrapped.reward_type == reward_type
            env.close()
    env = gym.make(arm.GOAL_GENERIC_ID, task="d", reward_type="dense")
    assert env.unwrapped.task.name == "D" and env.unwrapped.reward_type == "dense"
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert set(space.spaces) == {"observation", "achieved_goal", "desired_goal"}
    assert space["observation"] == arm.make_env("D").observation_space  # the flat one, Box(23)
    assert space["achieved_goal"].shape == space["desired_goal"].shape == (GOAL_SIZE,)
    env.close()
    with pytest.raises(ValueError, match="reward_type must be one of sparse, dense"):
        arm.make_env("A", goal_conditioned=True, reward_type="shaped")


@pytest.mark.parametrize("distribution", ["wide", "paper"])
def test_start_distributions_and_the_flat_observation(distribution: str) -> None:
    """Same seed, same actions: the Dict's observation is the flat env's, the desired goal is
    the episode's target, and the dense reward and termination are the flat env's."""
    goal = arm.make_env("E", goal_conditioned=True, reward_type="dense",
                        distribution=distribution)
    flat = arm.make_env("E", distribution=distribution)
    controller = ScriptedController()
    for seed in range(3):
        g, _ = goal.reset(seed=seed)
        f, _ = flat.reset(seed=seed)
        controller.reset()
        np.testing.assert_array_equal(g["observation"], f)
        np.testing.assert_array_equal(g["desired_goal"][:2], flat.target_position())
        np.testing.assert_array_equal(g["desired_goal"][2:], 0.0)
        done = False
        while not done:
            a = controller(f)
            g, rg, tg, ug, _ = goal.step(a)
            f, rf, tf, uf, _ = flat.step(a)
            np.testing.assert_array_equal(g["observation"], f)
            assert rg == pytest.approx(rf, abs=1e-12)
            assert (tg, ug) == (tf, uf)
            done = tf or uf
        assert tf, f"scripted episode {seed} did not succeed"


def _rollout(env: gym.Env, seeds: range, scripted: bool) -> list[tuple]:
    """(obs, reward, terminated, info) of every step of one episode per seed."""
    controller = ScriptedController()
    out = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        controller.reset()
        done = False
        while not done:
            a = controller(obs["observation"]) if scripted else env.action_space.sample()
            obs, reward, terminated, truncated, info = env.step(a)
            out.append((obs, reward, terminated, info))
            done = terminated or truncated
    return out


@pytest.mark.parametrize("reward_type", REWARD_TYPES)
def test_the_reward_is_recomputed_from_observations_alone(reward_type: str) -> None:
    """Random and scripted episodes: every step's reward and termination equal the pure
    functions of the step's observed goals, one by one and over the whole batch."""
    env = arm.make_env("A", goal_conditioned=True, reward_type=reward_type)
    steps = _rollout(env, range(2), scripted=False) + _rollout(env, range(3), scripted=True)
    w, place0 = RewardWeights(), env.place_initial
    for obs, reward, terminated, info in steps:
        ag, dg = obs["achieved_goal"], obs["desired_goal"]
        assert reward == env.compute_reward(ag, dg, info)
        assert reward == goal_reward(ag.copy(), dg.copy(), w, place0, reward_type)
        assert terminated == bool(env.compute_terminated(ag, dg, info))
    ag = np.stack([s[0]["achieved_goal"] for s in steps])
    dg = np.stack([s[0]["desired_goal"] for s in steps])
    rewards = np.array([s[1] for s in steps])
    infos = np.array([s[3] for s in steps])
    batch = env.compute_reward(ag, dg, infos)
    assert batch.shape == (len(steps),)
    np.testing.assert_array_equal(batch, rewards)
    np.testing.assert_array_equal(env.compute_terminated(ag, dg, infos),
                                  [s[2] for s in steps])
    assert not env.compute_truncated(ag, dg, infos).any()
    assert sum(s[2] for s in steps) == 3  # the scripted episodes succeeded
    if reward_type == "sparse":
        assert set(np.unique(rewards)) == {-1.0, 0.0}
    # (N, k) with any leading shape
    assert env.compute_reward(ag.reshape(1, -1, GOAL_SIZE), dg.reshape(1, -1, GOAL_SIZE),
                              None).shape == (1, len(steps))


def test_relabelled_goals() -> None:
    """Hindsight relabelling: the desired goal replaced by a later achieved goal (same
    layout) is success exactly where the cylinder rests there, carried, magnet off."""
    env = arm.make_env("A", goal_conditioned=True)
    steps = _rollout(env, range(1), scripted=True)
    ag = np.stack([s[0]["achieved_goal"] for s in steps])
    final = np.broadcast_to(ag[-1], ag.shape)
    rewards = env.compute_reward(ag, final, None)
    assert rewards[-1] == 0.0 and rewards[0] == -1.0
    # the desired goal's other entries are not read
    noisy = final.copy()
    noisy[:, 2:] = 7.0
    np.testing.assert_array_equal(env.compute_reward(ag, noisy, None), rewards)
    with pytest.raises(ValueError, match="last axis of 11"):
        env.compute_reward(ag[:, :2], final[:, :2], None)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.4), st.floats(0.0, 3.2), st.floats(0.0, 0.4),
                          st.floats(-0.005, 0.3), st.booleans(), st.booleans(), st.booleans()),
                min_size=1, max_size=20), st.floats(0.0, 0.4))
def test_the_vectorised_staged_reward_is_the_scalar_one(rows, place_initial) -> None:
    w = RewardWeights()
    cols = [np.array(c) for c in zip(*rows, strict=True)]
    reward, success = staged_reward_batch(*cols[:3], place_initial, cols[3],
                                          *cols[4:], w=w)
    for i, (reach, tilt, place, lift, carried, resting, magnet) in enumerate(rows):
        t = compute_reward(RewardInputs(reach, tilt, place, place_initial, lift, carried,
                                        resting, magnet), w)
        assert reward[i] == t.reward and success[i] == t.is_success


def test_the_goal_holds_the_resting_test() -> None:
    """Success needs a resting cylinder: moving, tilted or lifted, it is not."""
    w = RewardWeights()
    ag = np.zeros(GOAL_SIZE)
    s = GOAL_SLICES
    ag[s["axis_cos"]], ag[s["magnet_on"]], ag[s["carried"]] = 1.0, -1.0, 1.0
    dg = np.zeros(GOAL_SIZE)
    assert goal_success(ag, dg, w)
    for name, value in (("cylinder_vel", 0.03), ("axis_cos", 0.9), ("lift", 0.003),
                        ("magnet_on", 1.0), ("carried", -1.0), ("cylinder_xy", 0.011)):
        bad = ag.copy()
        bad[s[name].start] = value
        assert not goal_success(bad, dg, w), name
