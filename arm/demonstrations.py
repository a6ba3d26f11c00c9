"""Scripted demonstrations as a source of transitions any replay buffer can be seeded with.

:func:`scripted_transitions` runs the scripted controller (:mod:`arm.scripted`) for one episode
per seed and yields every step as a :class:`Transition`.  A buffer takes what it needs::

    for t in scripted_transitions(env, seeds):
        buffer.add(t.obs, t.executed, t.reward, t.next_obs, t.terminated)

It works on the flat and the goal-conditioned environment (the controller reads
``obs["observation"]`` of the latter; the transition holds the whole observation).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from arm.curriculum import scripted_action
from arm.scripted import ScriptedController


@dataclass(frozen=True)
class Transition:
    """One environment step.

    Attributes:
        obs: the observation the action was chosen in.
        action: the action as commanded (float64, clipped to [-1, 1]).
        executed: the action as executed (the env's ``info["executed_action"]``,
            :func:`arm.env.executed_action`: magnet +-1).
        reward, next_obs, terminated, truncated, info: what ``env.step`` returned.
    """

    obs: Any
    action: np.ndarray
    executed: np.ndarray
    reward: float
    next_obs: Any
    terminated: bool
    truncated: bool
    info: dict[str, Any]


def scripted_transitions(env: gym.Env, seeds: Iterable[int],
                         controller: ScriptedController | None = None) -> Iterator[Transition]:
    """Every step of one scripted episode per seed (``env.reset(seed=seed)``), in order.

    Args:
        env: an arm environment (not wrapped in :class:`arm.curriculum.ScriptedPrefix`, which
            would override nothing here but counts its resets).
        seeds: the episodes' environment seeds.
        controller: the scripted controller (a fresh one if omitted); reset every episode.
    """
    controller = controller or ScriptedController()
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        controller.reset()
        while True:
            action = scripted_action(controller, obs)
            obs2, reward, terminated, truncated, info = env.step(action)
            yield Transition(obs, action, info["executed_action"], float(reward), obs2,
                             bool(terminated), bool(truncated), info)
            obs = obs2
            if terminated or truncated:
                break
