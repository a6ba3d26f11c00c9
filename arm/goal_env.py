"""``GoalArmRelocateEnv``: the relocation task with Gymnasium-Robotics' goal-conditioned API.

The same arm, physics, start and target distributions and actions as
:class:`arm.env.ArmRelocateEnv`; the observation is a ``Dict`` with

* ``observation``: the flat env's observation (``Box(23)``, float32, unchanged),
* ``achieved_goal``: the cylinder's (x, y) and what the reward needs besides
  (:data:`arm.goal.GOAL_FIELDS`, ``Box(11)``, float64),
* ``desired_goal``: the target (x, y), then zeros (same layout, only (x, y) read),

and :meth:`compute_reward` ``(achieved_goal, desired_goal, info)`` is vectorised and reads
nothing but the goals (``info`` is ignored): the reward every step returns *is*
``compute_reward`` of the step's goals. ``reward_type="sparse"`` (default, as in
Gymnasium-Robotics) is 0 on success and -1 otherwise; ``"dense"`` is the flat env's staged
reward. Episodes terminate on success (:meth:`compute_terminated`) as in the flat env.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from arm.env import ArmRelocateEnv
from arm.goal import (
    GOAL_LIMIT,
    GOAL_SIZE,
    GOAL_SLICES,
    REWARD_TYPES,
    SPARSE,
    goal_reward,
    goal_success,
)
from arm.tasks import Task

GoalObs = dict[str, np.ndarray]


class GoalArmRelocateEnv(ArmRelocateEnv):
    """Relocate the cylinder of ``task``, observed as Dict(observation, achieved_goal,
    desired_goal).

    Args:
        task: as :class:`arm.env.ArmRelocateEnv`.
        reward_type: ``"sparse"`` or ``"dense"``.
        kwargs: every other :class:`arm.env.ArmRelocateEnv` keyword (``distribution``, ...).
    """

    def __init__(self, task: str | Task = "A", reward_type: str = SPARSE,
                 **kwargs: Any) -> None:
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {', '.join(REWARD_TYPES)}, "
                             f"got {reward_type!r}")
        super().__init__(task, **kwargs)
        self.reward_type = reward_type
        #: The task's nominal start-to-target distance: the reward's stage-0 r4 (a constant).
        self.place_initial = float(np.linalg.norm(self.task.target_xy - self.task.start_xy))
        goal_space = gym.spaces.Box(-GOAL_LIMIT, GOAL_LIMIT, (GOAL_SIZE,), np.float64)
        self.observation_space = gym.spaces.Dict({
            "observation": self.observation_space,
            "achieved_goal": goal_space,
            "desired_goal": goal_space,
        })

    # ------------------------------------------------------------------ goal-based API
    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                       info: Any = None) -> np.ndarray:
        """The reward of each goal pair (any leading shape; ``info`` is not read)."""
        return goal_reward(achieved_goal, desired_goal, self.weights, self.place_initial,
                           self.reward_type)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                           info: Any = None) -> np.ndarray:
        """Success of each goal pair: the episode terminates on it."""
        return goal_success(achieved_goal, desired_goal, self.weights)

    def compute_truncated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                          info: Any = None) -> np.ndarray:
        """False for every pair: truncation is the time limit (``episode_steps``)."""
        ag = np.asarray(achieved_goal)
        return np.zeros(ag.shape[:-1], dtype=bool)

    # ------------------------------------------------------------------ Gymnasium API
    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[GoalObs, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        goals = self._goal_obs(obs)
        info["is_success"] = bool(self.compute_terminated(goals["achieved_goal"],
                                                          goals["desired_goal"]))
        return goals, info

    def step(self, action: np.ndarray) -> tuple[GoalObs, float, bool, bool, dict[str, Any]]:
        obs, _, _, _, info = super().step(action)
        goals = self._goal_obs(obs)
        ag, dg = goals["achieved_goal"], goals["desired_goal"]
        reward = float(self.compute_reward(ag, dg, info))
        terminated = bool(self.compute_terminated(ag, dg, info))
        truncated = self._steps >= self.episode_steps and not terminated
        info["reward"], info["is_success"] = reward, terminated
        return goals, reward, terminated, truncated, info

    # ------------------------------------------------------------------ helpers
    def _goal_obs(self, obs: np.ndarray) -> GoalObs:
        d, ix, inp = self.data, self.index, self._inputs
        assert inp is not None
        s = GOAL_SLICES
        ag = np.zeros(GOAL_SIZE)
        ag[s["cylinder_xy"]] = d.xpos[ix.body_cylinder, :2]
        ag[s["lift"]] = inp.lift
        ag[s["cylinder_vel"]] = d.qvel[ix.qvel_cylinder : ix.qvel_cylinder + 3]
        ag[s["axis_cos"]] = d.xmat[ix.body_cylinder, 8]
        ag[s["reach"]] = inp.reach
        ag[s["tilt"]] = inp.tilt
        ag[s["magnet_on"]] = 1.0 if inp.magnet_on else -1.0
        ag[s["carried"]] = 1.0 if inp.carried else -1.0
        dg = np.zeros(GOAL_SIZE)
        dg[s["cylinder_xy"]] = self._target
        return {"observation": obs,
                "achieved_goal": np.clip(ag, -GOAL_LIMIT, GOAL_LIMIT),
                "desired_goal": np.clip(dg, -GOAL_LIMIT, GOAL_LIMIT)}
