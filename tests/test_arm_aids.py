"""The learning aids as reusable parts: the executed action in ``info``, the scripted-prefix
wrapper and its curriculum, the demonstrations as a transition source."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import arm
from arm.curriculum import PREFIX_OPTION, PrefixCurriculum, ScriptedPrefix
from arm.demonstrations import scripted_transitions
from arm.env import executed_action
from arm.scripted import ScriptedController


def test_the_env_reports_the_executed_action() -> None:
    env = arm.make_env("A")
    env.reset(seed=0)
    for a, magnet in (([0.2, -2.0, 0.0, 1.0, 0.3], 1.0), ([0.0, 0.0, 0.0, 0.0, 0.0], -1.0),
                      ([0.0, 0.0, 0.0, 0.0, -0.01], -1.0), ([0.0, 0.0, 0.0, 0.0, 7.0], 1.0)):
        _, _, _, _, info = env.step(np.array(a))
        ex = info["executed_action"]
        assert ex.dtype == np.float64 and ex.shape == (arm.ACTION_SIZE,)
        np.testing.assert_array_equal(ex[:4], np.clip(a[:4], -1.0, 1.0))
        assert ex[arm.MAGNET_ACTION] == magnet
        assert env.magnet_on == (magnet > 0)
        np.testing.assert_array_equal(ex, executed_action(np.array(a)))


def _scripted_episode(env, seed: int) -> list[tuple[np.ndarray, np.ndarray, float]]:
    controller = ScriptedController()
    obs, _ = env.reset(seed=seed)
    controller.reset()
    out, done = [], False
    while not done:
        a = np.clip(np.asarray(controller(obs), dtype=np.float64), -1.0, 1.0)
        obs2, r, term, trunc, _ = env.step(a)
        out.append((obs, a, r))
        obs, done = obs2, term or trunc
    return out


def test_a_scripted_prefix_then_the_agent() -> None:
    """The first k steps are the scripted controller's whatever the agent passes (the same
    steps as the controller on the plain env); from step k the agent's actions run."""
    k = 12
    env = ScriptedPrefix(arm.make_env("B"))
    reference = _scripted_episode(arm.make_env("B"), seed=5)
    obs, info = env.reset(seed=5, options={PREFIX_OPTION: k})
    assert info[PREFIX_OPTION] == k == env.prefix_steps
    junk = np.array([1.0, 1.0, -1.0, 1.0, -1.0])
    for t in range(k):
        assert env.guiding
        np.testing.assert_array_equal(obs, reference[t][0])
        obs, r, _, _, info = env.step(junk)
        assert info["guided"] and r == reference[t][2]
        np.testing.assert_array_equal(info["executed_action"], executed_action(reference[t][1]))
    assert not env.guiding
    _, _, _, _, info = env.step(junk)
    assert not info["guided"]
    np.testing.assert_array_equal(info["executed_action"], junk)
    # a new episode without the option and without a curriculum: no prefix
    _, info = env.reset(seed=5)
    assert info[PREFIX_OPTION] == 0 and not env.guiding
    for bad in (-1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="prefix_steps must be a whole number >= 0"):
            env.reset(seed=0, options={PREFIX_OPTION: bad})


def test_the_curriculum_draws_from_seed_and_episode() -> None:
    cur = PrefixCurriculum(start=1.0, end=0.0, decay_episodes=10, max_steps=30)
    assert cur.probability(0) == 1.0 and cur.probability(5) == 0.5
    assert cur.probability(10) == cur.probability(99) == 0.0
    draws = [cur.prefix_steps(3, i) for i in range(10)]
    assert draws == [cur.prefix_steps(3, i) for i in range(10)]  # reproducible
    assert 1 <= draws[0] <= 30 and cur.prefix_steps(3, 10) == 0
    assert PrefixCurriculum(max_steps=0).prefix_steps(0, 0) == 0
    env = ScriptedPrefix(arm.make_env("A"), curriculum=cur, seed=3)
    got = []
    for i in range(10):
        _, info = env.reset(seed=i)
        got.append(info[PREFIX_OPTION])
    assert got == draws and env.episode == 10


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_the_wrapper_passes_the_checker_and_wraps_the_goal_variant() -> None:
    # (with a curriculum the prefix changes from one reset to the next by design, so the
    # checker's same-seed determinism test holds only without one)
    check_env(ScriptedPrefix(arm.make_env("C")), skip_render_check=True)
    env = ScriptedPrefix(arm.make_env("C", goal_conditioned=True, reward_type="dense"))
    obs, _ = env.reset(seed=2, options={PREFIX_OPTION: 50})
    done = False
    while not done:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert info["guided"]
        assert r == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        done = term or trunc
    assert term  # the whole episode scripted: it succeeds


def test_demonstrations_are_the_scripted_episodes() -> None:
    env = arm.make_env("D")
    seeds = [11, 12]
    got = list(scripted_transitions(env, seeds))
    reference = [s for seed in seeds for s in _scripted_episode(arm.make_env("D"), seed)]
    assert len(got) == len(reference)
    for t, (obs, a, r) in zip(got, reference, strict=True):
        np.testing.assert_array_equal(t.obs, obs)
        np.testing.assert_array_equal(t.action, a)
        np.testing.assert_array_equal(t.executed, executed_action(a))
        assert t.reward == r
    ends = [i for i, t in enumerate(got) if t.terminated or t.truncated]
    assert ends[-1] == len(got) - 1 and len(ends) == 2
    assert all(t.terminated for t in got if t.terminated or t.truncated)  # both succeed
    np.testing.assert_array_equal(got[0].next_obs, got[1].obs)


def test_demonstrations_seed_any_buffer_from_the_goal_variant() -> None:
    env = arm.make_env("A", goal_conditioned=True)
    buffer: list[tuple] = []  # a buffer of Dict observations, as a HER agent keeps them
    for t in scripted_transitions(env, [0]):
        buffer.append((t.obs, t.executed, t.reward, t.next_obs, t.terminated))
    rewards = env.compute_reward(np.stack([b[3]["achieved_goal"] for b in buffer]),
                                 np.stack([b[3]["desired_goal"] for b in buffer]), None)
    np.testing.assert_array_equal(rewards, [b[2] for b in buffer])
    assert buffer[-1][4] and rewards[-1] == 0.0
