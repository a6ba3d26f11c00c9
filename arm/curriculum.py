"""The scripted-prefix curriculum as a Gymnasium wrapper.

For the first ``k`` steps of an episode the scripted controller (:mod:`arm.scripted`) drives
the arm, whatever action the agent passes; from step ``k`` on the agent's actions are executed.
The agent so takes over from states along the scripted trajectory (above the cylinder, holding
it, above the target, ...) that exploration from the start rarely reaches.  Every step's
``info`` says whether it was ``guided`` and what was executed (``executed_action``), so any
agent can store the transition it really made.

``k`` is chosen per episode: ``reset(options={"prefix_steps": k})``, or, without that option,
drawn by a :class:`PrefixCurriculum` from the wrapper's seed and its episode counter (not
from the reset's seed: two resets with one seed may get different prefixes; pass the option
for a prefix that is a function of the episode).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from arm.scripted import ScriptedController

#: ``reset`` option naming the number of scripted steps of the episode.
PREFIX_OPTION = "prefix_steps"


@dataclass(frozen=True)
class PrefixCurriculum:
    """How many first steps of an episode are scripted: with probability ``p(episode)``
    (``start`` decayed linearly to ``end`` over ``decay_episodes``) a number uniform in
    ``1..max_steps``, else 0.

    Attributes:
        start, end: probability of a scripted prefix at episode 0 and after the decay.
        decay_episodes: episodes over which the probability moves from start to end.
        max_steps: the longest prefix (0: never a prefix).
    """

    start: float = 0.5
    end: float = 0.3
    decay_episodes: int = 800
    max_steps: int = 30

    def probability(self, episode: int) -> float:
        frac = min(1.0, episode / max(1, self.decay_episodes))
        return self.start + frac * (self.end - self.start)

    def prefix_steps(self, seed: int, episode: int) -> int:
        """The prefix length of ``episode``, drawn from its own generator
        (``SeedSequence([seed, 4, episode])``): independent of the episodes before it, so a
        resumed run draws the same."""
        rng = np.random.default_rng(np.random.SeedSequence([seed, 4, episode]))
        if self.max_steps < 1 or rng.random() >= self.probability(episode):
            return 0
        return int(rng.integers(1, self.max_steps + 1))


def _as_policy_input(obs: Any) -> np.ndarray:
    """The flat observation the scripted controller reads (``obs["observation"]`` of a
    goal-conditioned observation)."""
    if isinstance(obs, Mapping):
        return np.asarray(obs["observation"])
    return np.asarray(obs)


def scripted_action(controller: Callable[[np.ndarray], np.ndarray], obs: Any) -> np.ndarray:
    """The controller's action for ``obs`` as float64, clipped to [-1, 1]."""
    return np.clip(np.asarray(controller(_as_policy_input(obs)), dtype=np.float64), -1.0, 1.0)


class ScriptedPrefix(gym.Wrapper):
    """Drive the first ``k`` steps of every episode with the scripted controller.

    While :attr:`guiding` is true, :meth:`step` ignores the action it is given and executes the
    controller's; ``info["guided"]`` is true for those steps.  ``reset``'s info holds
    ``prefix_steps`` (this episode's ``k``).

    Args:
        env: an arm environment (flat or goal-conditioned).
        curriculum: draws ``k`` when ``reset`` is not given ``options={"prefix_steps": k}``
            (``None``: no prefix unless asked for).
        seed: the curriculum's seed (episode ``i``'s ``k`` is ``curriculum.prefix_steps(seed,
            i)``; :attr:`episode` counts the resets and may be set).
        controller: the scripted controller (a fresh :class:`ScriptedController` if omitted);
            its ``reset()`` is called at every reset.
    """

    def __init__(self, env: gym.Env, curriculum: PrefixCurriculum | None = None,
                 seed: int = 0, controller: ScriptedController | None = None) -> None:
        super().__init__(env)
        self.curriculum = curriculum
        self.curriculum_seed = seed
        self.controller = controller or ScriptedController()
        self.episode = 0
        self._prefix = 0
        self._t = 0
        self._obs: Any = None

    @property
    def guiding(self) -> bool:
        """Whether the next step is the scripted controller's."""
        return self._t < self._prefix

    @property
    def prefix_steps(self) -> int:
        return self._prefix

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if options is not None and PREFIX_OPTION in options:
            k = options[PREFIX_OPTION]
            if not isinstance(k, int | np.integer) or isinstance(k, bool) or k < 0:
                raise ValueError(f"{PREFIX_OPTION} must be a whole number >= 0, got {k!r}")
            prefix = int(k)
        elif self.curriculum is not None:
            prefix = self.curriculum.prefix_steps(self.curriculum_seed, self.episode)
        else:
            prefix = 0
        self.episode += 1
        obs, info = self.env.reset(seed=seed, options=options)
        self.controller.reset()
        self._prefix, self._t, self._obs = prefix, 0, obs
        info = dict(info)
        info[PREFIX_OPTION] = prefix
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        guided = self.guiding
        if guided:
            action = scripted_action(self.controller, self._obs)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._t += 1
        self._obs = obs
        info = dict(info)
        info["guided"] = guided
        return obs, reward, terminated, truncated, info
