"""pechain's simulated robot: a 4-DoF electromagnet arm relocating an iron cylinder (MuJoCo).

Importing this package registers the Gymnasium ids ``Arm-Relocate-v0`` (``task=`` keyword, default
``"A"``) and ``Arm-RelocateA-v0`` ... ``Arm-RelocateF-v0``, and the goal-conditioned variant's
``Arm-RelocateGoal-v0`` (``task=``, ``reward_type=``), ``Arm-RelocateGoalA-v0`` ... (sparse) and
``Arm-RelocateGoalADense-v0`` ... (dense).  See docs/arm.md.

For other components:

* :data:`OBS_SIZE` -- length of the observation vector; :data:`ACTION_SIZE` -- 5;
  :data:`MAGNET_ACTION` -- index of the magnet command in the action (on when > 0).
* :func:`make_env` -- build the environment for a task without Gymnasium's wrappers
  (``goal_conditioned=True``: :class:`arm.goal_env.GoalArmRelocateEnv`).
* :mod:`arm.curriculum` (``ScriptedPrefix``) and :mod:`arm.demonstrations`
  (``scripted_transitions``) -- the learning aids, for any agent.
"""

from __future__ import annotations

import os

# Headless offscreen rendering: MuJoCo picks its OpenGL backend when it is first imported, so the
# default has to be set before that.  An explicit MUJOCO_GL (e.g. osmesa) always wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from typing import Any  # noqa: E402

from arm.env import ACTION_SIZE, MAGNET_ACTION, ArmRelocateEnv  # noqa: E402
from arm.goal_env import GoalArmRelocateEnv  # noqa: E402
from arm.observation import OBS_SIZE  # noqa: E402
from arm.registration import (  # noqa: E402
    GENERIC_ID,
    GOAL_GENERIC_ID,
    goal_task_id,
    register_envs,
    task_id,
)
from arm.reward import RewardWeights  # noqa: E402
from arm.tasks import TASK_NAMES, TASKS, Task, get_task  # noqa: E402

__all__ = [
    "ACTION_SIZE",
    "GENERIC_ID",
    "GOAL_GENERIC_ID",
    "MAGNET_ACTION",
    "OBS_SIZE",
    "TASKS",
    "TASK_NAMES",
    "ArmRelocateEnv",
    "GoalArmRelocateEnv",
    "RewardWeights",
    "Task",
    "get_task",
    "goal_task_id",
    "make_env",
    "task_id",
]


def make_env(task: str | Task = "A", goal_conditioned: bool = False,
             **kwargs: Any) -> ArmRelocateEnv:
    """Build the relocation environment for ``task`` ("A".."F"); kwargs go to the constructor.

    ``goal_conditioned=True`` builds the Dict-observation variant
    (:class:`GoalArmRelocateEnv`; it takes ``reward_type="sparse"`` or ``"dense"``).

    Raises:
        ValueError: for an unknown task, naming the allowed ones.
    """
    if goal_conditioned:
        return GoalArmRelocateEnv(task=task, **kwargs)
    return ArmRelocateEnv(task=task, **kwargs)


register_envs()
