"""Start and target distributions: within their documented bounds, drawn from the episode
seed, different for different seeds, and the paper's exact tasks unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

import arm
from arm.env import HOME_POSE
from arm.tasks import DISTRIBUTIONS, TASK_NAMES, TASKS, draw_point, get_distribution

SEEDS = range(40)


def _start(env: arm.ArmRelocateEnv, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(joint set-points, cylinder start, target) of one reset."""
    env.reset(seed=seed)
    return env.data.act[env.index.act_arm].copy(), env.start_position(), env.target_position()


@pytest.mark.parametrize("task", TASK_NAMES)
def test_wide_starts_and_targets_stay_inside_their_bounds(task):
    dist = DISTRIBUTIONS["wide"]
    env = arm.make_env(task)
    nominal = TASKS[task]
    for seed in SEEDS:
        q0, start, target = _start(env, seed)
        assert np.all(np.abs(q0 - HOME_POSE) <= dist.joint_half_width)
        assert np.all(np.abs(start - nominal.start_xy) <= dist.start_half_width)
        assert np.all(np.abs(target - nominal.target_xy) <= dist.target_half_width)
        for xy in (start, target):
            assert dist.reach[0] <= math.hypot(*xy) <= dist.reach[1]
        assert np.linalg.norm(target - start) >= dist.min_separation
        # the observation carries the episode's target, and the cylinder lies at its start
        obs = arm.observation.decode(env._measure()[0])
        assert np.allclose(obs["target_pos"], target, atol=1e-6)
        assert np.allclose(env.cylinder_position()[:2], start, atol=2e-3)


def test_wide_distribution_covers_its_square():
    """The draws spread over the square, not just near its centre (task C: fully inside the
    ring, so uniform over the whole square)."""
    env = arm.make_env("C")
    starts = np.array([_start(env, s)[1] for s in range(200)]) - TASKS["C"].start_xy
    targets = np.array([_start(env, s)[2] for s in range(200)]) - TASKS["C"].target_xy
    for pts in (starts, targets):
        assert np.all(pts.max(axis=0) > 0.012) and np.all(pts.min(axis=0) < -0.012)


def test_same_seed_same_episode_other_seed_other_episode():
    a, b = arm.make_env("B"), arm.make_env("B")
    for seed in (0, 7, 123456789, 2**32 + 5):
        for x, y in zip(_start(a, seed), _start(b, seed), strict=True):
            assert np.array_equal(x, y)
    draws = {tuple(np.concatenate(_start(a, s)).round(9)) for s in SEEDS}
    assert len(draws) == len(SEEDS)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_paper_distribution_is_the_papers_task_as_first_built(task):
    """The paper variant draws exactly what the env drew before the distributions existed:
    joints +-0.02 rad, then the cylinder +-3 mm, then its yaw, from the seed's generator;
    the target is the nominal one."""
    env = arm.make_env(task, distribution="paper")
    for seed in range(5):
        q0, start, target = _start(env, seed)
        rng = np.random.default_rng(seed)  # gymnasium's np_random for an int seed
        assert np.array_equal(q0, HOME_POSE + rng.uniform(-0.02, 0.02, 4))
        assert np.array_equal(start, TASKS[task].start_xy + rng.uniform(-0.003, 0.003, 2))
        assert np.array_equal(target, TASKS[task].target_xy)


def test_the_scripted_controller_solves_wide_episodes():
    """The wide starts are reachable and solvable in 50 steps (task B: the longest carry)."""
    from arm.scripted import ScriptedController, run_episode

    env, ctl = arm.make_env("B"), ScriptedController()
    assert sum(run_episode(env, ctl, seed)["success"] for seed in range(8)) == 8


def test_bad_distribution_names_and_impossible_draws():
    with pytest.raises(ValueError, match="unknown start distribution 'far'.*wide, paper"):
        arm.make_env("A", distribution="far")
    assert get_distribution(" Paper ") is DISTRIBUTIONS["paper"]
    with pytest.raises(ValueError, match="no acceptable point"):
        draw_point(np.random.default_rng(0), np.zeros(2), 0.01, lambda xy: False)
