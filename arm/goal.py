"""The goal vectors of the goal-conditioned variant and its reward, as pure vectorised functions.

``achieved_goal`` holds the cylinder's (x, y) -- the part a goal names -- followed by everything
else the reward and success need (:data:`GOAL_FIELDS`, physical units, float64), so
:func:`goal_reward` is a function of the observed goals alone: the Markovian form of the flat
env's reward, whose resting test reads the cylinder's speed and tilt, which the flat
observation does not hold. ``desired_goal`` has the same layout (so hindsight relabelling can
copy an achieved goal into it): the target (x, y), then zeros; only its (x, y) is read.

Both functions take goals of shape ``(GOAL_SIZE,)`` or ``(N, GOAL_SIZE)`` (any leading
shape) and return one value per goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arm.reward import (
    COS_UPRIGHT,
    REST_HEIGHT_TOL,
    REST_SPEED,
    RewardWeights,
    staged_reward_batch,
)

SPARSE = "sparse"
DENSE = "dense"
REWARD_TYPES: tuple[str, ...] = (SPARSE, DENSE)


@dataclass(frozen=True)
class GoalField:
    name: str
    size: int
    unit: str
    doc: str


#: The achieved goal's layout, in order (docs/arm.md has the same table).
GOAL_FIELDS: tuple[GoalField, ...] = (
    GoalField("cylinder_xy", 2, "m", "cylinder centre x y (desired goal: the target)"),
    GoalField("lift", 1, "m", "cylinder centre height above its settled height"),
    GoalField("cylinder_vel", 3, "m/s", "cylinder centre's linear velocity x y z"),
    GoalField("axis_cos", 1, "-", "cosine of the cylinder axis' inclination from vertical"),
    GoalField("reach", 1, "m", "r1: magnet face to cylinder top-face centre"),
    GoalField("tilt", 1, "rad", "r2: magnet axis' inclination from straight down"),
    GoalField("magnet_on", 1, "-", "+1 magnet on, -1 off"),
    GoalField("carried", 1, "-", "+1 in the reward's carried stage, else -1"),
)
GOAL_SIZE: int = sum(f.size for f in GOAL_FIELDS)
#: Goals are clipped to +-GOAL_LIMIT (the spaces' bounds; reachable states stay below ~3).
GOAL_LIMIT: float = 100.0


def _slices() -> dict[str, slice]:
    out, start = {}, 0
    for f in GOAL_FIELDS:
        out[f.name] = slice(start, start + f.size)
        start += f.size
    return out


GOAL_SLICES: dict[str, slice] = _slices()


def _goals(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ag = np.asarray(achieved, dtype=np.float64)
    dg = np.asarray(desired, dtype=np.float64)
    if ag.shape[-1:] != (GOAL_SIZE,) or dg.shape[-1:] != (GOAL_SIZE,):
        raise ValueError(f"goals must have a last axis of {GOAL_SIZE}, got achieved "
                         f"{ag.shape} and desired {dg.shape}")
    return ag, dg


def _terms(ag: np.ndarray, dg: np.ndarray) -> dict[str, np.ndarray]:
    s = GOAL_SLICES
    vel = ag[..., s["cylinder_vel"]]
    lift = ag[..., s["lift"].start]
    resting = (np.abs(lift) < REST_HEIGHT_TOL) & (ag[..., s["axis_cos"].start] > COS_UPRIGHT) \
        & (np.sum(vel * vel, axis=-1) < REST_SPEED**2)
    return {
        "reach": ag[..., s["reach"].start], "tilt": ag[..., s["tilt"].start],
        "place": np.hypot(ag[..., 0] - dg[..., 0], ag[..., 1] - dg[..., 1]),
        "lift": lift, "carried": ag[..., s["carried"].start] > 0.0, "resting": resting,
        "magnet_on": ag[..., s["magnet_on"].start] > 0.0,
    }


def goal_success(achieved: np.ndarray, desired: np.ndarray,
                 w: RewardWeights) -> np.ndarray:
    """Success (:func:`arm.reward.is_success`) per goal pair, as bools."""
    t = _terms(*_goals(achieved, desired))
    return t["carried"] & t["resting"] & ~t["magnet_on"] & (t["place"] < w.success_radius)


def goal_reward(achieved: np.ndarray, desired: np.ndarray, w: RewardWeights,
                place_initial: float, reward_type: str = SPARSE) -> np.ndarray:
    """The reward per goal pair: ``sparse`` 0 on success, else -1; ``dense`` the flat env's
    staged reward (:mod:`arm.reward`; ``place_initial`` is the task's nominal start-to-target
    distance, its stage-0 r4)."""
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"reward_type must be one of {', '.join(REWARD_TYPES)}, "
                         f"got {reward_type!r}")
    t = _terms(*_goals(achieved, desired))
    reward, success = staged_reward_batch(place_initial=place_initial, w=w, **t)
    if reward_type == SPARSE:
        return np.where(success, 0.0, -1.0)
    return reward
