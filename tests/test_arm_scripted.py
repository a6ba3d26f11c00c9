"""The scripted IK controller solves every task from randomised starts (physical feasibility)."""

from __future__ import annotations

import numpy as np
import pytest

import arm
from arm.scripted import ScriptedController, main, run_episode

SEEDS = range(100, 104)  # a few randomised starts per task keeps CI quick


@pytest.mark.parametrize("distribution", ["paper", "wide"])
@pytest.mark.parametrize("task", arm.TASK_NAMES)
def test_scripted_controller_solves_task(task: str, distribution: str) -> None:
    # On the wide distribution the scripted controller is slow on a few long task-F carries
    # (47/60 in 50 steps, 60/60 in 60: docs/arm.md), so its episodes get 60 steps there.
    steps = 60 if distribution == "wide" else 50
    env = arm.make_env(task, distribution=distribution, episode_steps=steps)
    controller = ScriptedController()
    for seed in SEEDS:
        result = run_episode(env, controller, seed)
        assert result["success"] == 1.0, f"task {task} seed {seed}: {result}"
        assert result["error_mm"] < 10.0
        assert result["steps"] < env.episode_steps


def test_success_requires_release_and_terminates_with_bonus() -> None:
    env = arm.make_env("C")
    controller = ScriptedController()
    obs, _ = env.reset(seed=5)
    controller.reset()
    rewards, infos = [], []
    terminated = truncated = False
    while not (terminated or truncated):
        action = controller(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        infos.append(info)
    assert terminated and not truncated
    assert infos[-1]["is_success"] and infos[-1]["carried"]
    assert obs[arm.observation.SLICES["magnet_on"]][0] == -1.0  # magnet off at success
    assert rewards[-1] > 0 > max(rewards[:-1])
    assert not any(i["is_success"] for i in infos[:-1])


def test_scripted_cli_reports_success_rate(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--task", "D", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "task D: 2/2 successes" in out


def test_scripted_cli_rejects_unknown_task() -> None:
    with pytest.raises(SystemExit):
        main(["--task", "Q", "--episodes", "1"])


def test_controller_actions_are_valid() -> None:
    env = arm.make_env("F")
    controller = ScriptedController()
    obs, _ = env.reset(seed=0)
    controller.reset()
    for _ in range(10):
        action = controller(obs)
        assert action.shape == (arm.ACTION_SIZE,)
        assert np.all(np.abs(action) <= 1.0)
        obs, *_ = env.step(action)
