"""Reward: eq. (1) of the paper, plus the staged shaping that makes its optimum the task's success.

Eq. (1) is ``R(S) = -(w1*r1 + w2*r2 + w3*r3 + w4*r4)`` with

* r1 -- distance (m) from the end effector (magnet face centre) to the cylinder (top-face centre),
* r2 -- inclination (rad) of the magnet axis from pointing straight down,
* r3 -- 0 if the magnet is close to the cylinder (r1 < ``close_distance``), else 1,
* r4 -- distance (m) in the table plane from the cylinder centre to the target.

Used verbatim, eq. (1) has an optimum that is *not* success (the prototype's DDPG never succeeded:
30 mm off costs 0.03 per step and nothing pays for lowering the cylinder or switching the magnet
off).  The reward actually returned therefore adds stages, all per-step terms ``<= 0``:

* stage 0 (cylinder not yet carried): r4 is frozen at the task's nominal start distance (pushing
  the cylinder along the table earns nothing) and a *height* term asks for the cylinder to be
  lifted to ``carry_height`` -- by the magnet gripping its top face (r1 < ``close_distance``);
* stage 1 (cylinder has been carried: lifted >= ``carried_height`` with the magnet on and close):
  r4 is live and the desired height falls linearly from ``carry_height`` at ``lower_radius`` from
  the target to zero at ``lower_floor``, so lowering is paid for only near the target;
* a *release* term charges for keeping the magnet on once the cylinder rests within tolerance;
* a constant *time* cost per step, and a bonus on success, which terminates the episode.

Since every non-terminal step costs at least ``time`` and only success ends an episode early with a
bonus, the return is maximised by succeeding as fast as possible.  All weights live in
:class:`RewardWeights`; eq. (1)'s four components and its plain value are reported in ``info``.
The environment keeps the stage flag and puts it in the observation, so the reward is a function
of the observed state (and the task).  Per-step rewards are in about [-3.7, 0] and the bonus is 5;
with a discount of 0.95, |Q| < 74 stays inside the +-128 range of the FPGA's 8.24 format.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: "Resting on the table": centre within this (m) of its settled height, ...
REST_HEIGHT_TOL = 0.002
#: ... its axis within 10 degrees of vertical (the cosine of the axis' inclination above this),
COS_UPRIGHT = math.cos(math.radians(10.0))
#: ... and its speed below this (m/s).
REST_SPEED = 0.02


@dataclass(frozen=True)
class RewardWeights:
    """Every reward weight and threshold, in one place (units in brackets).

    The first four are eq. (1)'s w1..w4; the DDPG issue may tune all of them.
    """

    reach: float = 5.0  # w1 [1/m]   end effector -> cylinder distance
    tilt: float = 0.3  # w2 [1/rad] magnet inclination from straight down
    proximity: float = 0.2  # w3 [-]     magnet not close to the cylinder
    place: float = 10.0  # w4 [1/m]   cylinder -> target distance (frozen in stage 0)
    height: float = 0.6  # [-] per carry_height of height error (lift, then lower)
    release: float = 0.3  # [-] magnet still on while the cylinder rests within tolerance
    time: float = 0.05  # [-] constant cost of every step that does not succeed
    success_bonus: float = 5.0  # [-] paid on the terminating successful step
    close_distance: float = 0.01  # [m] r1 below this counts as "magnet close" (r3 = 0)
    carry_height: float = 0.03  # [m] desired lift of the cylinder while carrying
    carried_height: float = 0.015  # [m] lift (magnet on and close) that marks "carried"
    carried_keep_radius: float = 0.02  # [m] resting farther than this from the target: not carried
    lower_radius: float = 0.02  # [m] distance to target where the desired height starts to drop
    lower_floor: float = 0.005  # [m] ... reaching 0 here (on the table well inside tolerance)
    success_radius: float = 0.01  # [m] task tolerance (paper: within 10 mm of the target)


@dataclass(frozen=True)
class RewardInputs:
    """Physical quantities the reward depends on, measured after a control step."""

    reach: float  # r1 [m]
    tilt: float  # r2 [rad]
    place: float  # r4 [m], live value
    place_initial: float  # the task's nominal start -> target distance [m] (stage-0 r4)
    lift: float  # cylinder height above its resting height [m]
    carried: bool  # stage flag, already updated for this step
    resting: bool  # cylinder upright, on the table and still
    magnet_on: bool


@dataclass(frozen=True)
class RewardTerms:
    """The reward of one step, its components, and whether the step succeeded."""

    r1: float
    r2: float
    r3: float
    r4: float
    eq1: float  # plain eq. (1) value with the same w1..w4
    height_cost: float
    release_cost: float
    time_cost: float
    bonus: float
    reward: float  # what the environment returns
    is_success: bool

    def as_info(self) -> dict[str, float | bool]:
        return dict(vars(self))


def is_success(inp: RewardInputs, w: RewardWeights) -> bool:
    """Carried through the air, resting on the table, within tolerance, magnet off."""
    return inp.carried and inp.resting and not inp.magnet_on and inp.place < w.success_radius


def compute_reward(inp: RewardInputs, w: RewardWeights) -> RewardTerms:
    """Evaluate eq. (1) and the staged reward for one step."""
    r1, r2, r4 = inp.reach, inp.tilt, inp.place
    r3 = 0.0 if r1 < w.close_distance else 1.0
    eq1 = -(w.reach * r1 + w.tilt * r2 + w.proximity * r3 + w.place * r4)
    lift_frac = min(max(inp.lift / w.carry_height, 0.0), 1.0)
    if inp.carried:
        place_term = w.place * r4
        desired = min(max((r4 - w.lower_floor) / (w.lower_radius - w.lower_floor), 0.0), 1.0)
        height_cost = w.height * abs(lift_frac - desired)
    else:
        # Only a lift *by the magnet, gripping the top face* is paid for: lifting the cylinder
        # stuck to the magnet by its side (r1 ~ 20 mm) never leads to a clean carry.
        held = inp.magnet_on and r1 < w.close_distance
        place_term = w.place * inp.place_initial
        height_cost = w.height * (1.0 - (lift_frac if held else 0.0))
    within = inp.carried and inp.resting and r4 < w.success_radius
    release_cost = w.release if (within and inp.magnet_on) else 0.0
    success = is_success(inp, w)
    time_cost = 0.0 if success else w.time
    bonus = w.success_bonus if success else 0.0
    shaped = -(w.reach * r1 + w.tilt * r2 + w.proximity * r3 + place_term)
    reward = shaped - height_cost - release_cost - time_cost + bonus
    return RewardTerms(
        r1=r1,
        r2=r2,
        r3=r3,
        r4=r4,
        eq1=eq1,
        height_cost=height_cost,
        release_cost=release_cost,
        time_cost=time_cost,
        bonus=bonus,
        reward=reward,
        is_success=success,
    )


def staged_reward_batch(
    reach: np.ndarray, tilt: np.ndarray, place: np.ndarray, place_initial: float,
    lift: np.ndarray, carried: np.ndarray, resting: np.ndarray, magnet_on: np.ndarray,
    w: RewardWeights,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`compute_reward`'s ``reward`` and ``is_success`` over arrays of inputs (the
    booleans as bool arrays), element by element; the same arithmetic, vectorised."""
    r3 = np.where(reach < w.close_distance, 0.0, 1.0)
    lift_frac = np.clip(lift / w.carry_height, 0.0, 1.0)
    desired = np.clip((place - w.lower_floor) / (w.lower_radius - w.lower_floor), 0.0, 1.0)
    held = magnet_on & (reach < w.close_distance)
    place_term = np.where(carried, w.place * place, w.place * place_initial)
    height_cost = np.where(carried, w.height * np.abs(lift_frac - desired),
                           w.height * (1.0 - np.where(held, lift_frac, 0.0)))
    within = carried & resting & (place < w.success_radius)
    release_cost = np.where(within & magnet_on, w.release, 0.0)
    success = carried & resting & ~magnet_on & (place < w.success_radius)
    time_cost = np.where(success, 0.0, w.time)
    bonus = np.where(success, w.success_bonus, 0.0)
    shaped = -(w.reach * reach + w.tilt * tilt + w.proximity * r3 + place_term)
    return shaped - height_cost - release_cost - time_cost + bonus, success
