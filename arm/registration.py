"""Gymnasium ids for the arm: ``Arm-Relocate-v0`` (task keyword) and one id per task, and the
goal-conditioned variant's ``Arm-RelocateGoal-v0`` (task and ``reward_type`` keywords),
``Arm-RelocateGoalA-v0`` ... (sparse) and ``Arm-RelocateGoalADense-v0`` ... (dense)."""

from __future__ import annotations

import gymnasium as gym

from arm.tasks import TASK_NAMES

ENTRY_POINT = "arm.env:ArmRelocateEnv"
GENERIC_ID = "Arm-Relocate-v0"
GOAL_ENTRY_POINT = "arm.goal_env:GoalArmRelocateEnv"
GOAL_GENERIC_ID = "Arm-RelocateGoal-v0"


def task_id(task: str) -> str:
    """Gymnasium id of one task, e.g. ``Arm-RelocateA-v0``."""
    return f"Arm-Relocate{task}-v0"


def goal_task_id(task: str, reward_type: str = "sparse") -> str:
    """Gymnasium id of one task's goal-conditioned variant, e.g. ``Arm-RelocateGoalA-v0``
    (sparse) or ``Arm-RelocateGoalADense-v0``."""
    return f"Arm-RelocateGoal{task}{'Dense' if reward_type == 'dense' else ''}-v0"


def _register(env_id: str, entry_point: str, **kwargs: object) -> None:
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point, kwargs=kwargs)


def register_envs() -> None:
    """Register all ids; idempotent, so re-importing ``arm`` is harmless.

    The time limit lives inside the environment (``episode_steps``, default 50 steps of 0.1 s), so
    no ``max_episode_steps`` is registered: pass ``episode_steps=`` to change it.
    """
    _register(GENERIC_ID, ENTRY_POINT, task="A")
    _register(GOAL_GENERIC_ID, GOAL_ENTRY_POINT, task="A", reward_type="sparse")
    for name in TASK_NAMES:
        _register(task_id(name), ENTRY_POINT, task=name)
        for reward_type in ("sparse", "dense"):
            _register(goal_task_id(name, reward_type), GOAL_ENTRY_POINT, task=name,
                      reward_type=reward_type)
