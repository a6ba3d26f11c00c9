"""A scripted inverse-kinematics controller for every task (no learning).

It proves that each task is physically solvable with this arm, magnet and episode length, and is
the baseline for learned policies.  It acts on the environment's observation vector only, like a
policy: approach above the cylinder, descend and switch the magnet on, lift, carry (correcting for
where the cylinder hangs under the face), lower onto the table, switch the magnet off.

Run ``python -m arm.scripted --task A --episodes 50`` to measure its success rate.
"""

from __future__ import annotations

import enum
import sys
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

from arm import observation
from arm.kinematics import ArmGeometry, inverse_kinematics
from arm.model import load_model
from generator.contract.errors import CliParser, positive_int, seed_int


class Phase(enum.IntEnum):
    APPROACH = 0
    DESCEND = 1
    LIFT = 2
    CARRY = 3
    LOWER = 4
    RELEASE = 5


class ScriptedController:
    """Stateful observation -> action policy; call :meth:`reset` at the start of each episode.

    Args:
        geometry: arm link lengths (read from the packaged model when omitted).
        gain: proportional gain (1/s) from joint-angle error to commanded rate.
        max_rate: servo rate limit (rad/s) that action 1.0 stands for.
        hover: height (m) of the magnet face above the cylinder top before descending.
        carry_lift: height (m) the cylinder is lifted for carrying.
        max_step: largest Cartesian step (m) of the face goal per control step.
    """

    def __init__(
        self,
        geometry: ArmGeometry | None = None,
        gain: float = 7.0,
        max_rate: float = 1.0,
        hover: float = 0.03,
        carry_lift: float = 0.035,
        max_step: float = 0.04,
    ) -> None:
        self.geometry = geometry or ArmGeometry.from_model(load_model())
        self.gain = gain
        self.max_rate = max_rate
        self.hover = hover
        self.carry_lift = carry_lift
        self.max_step = max_step
        self.phase = Phase.APPROACH
        self._rest_top = 0.0
        self._offset = np.zeros(2)

    def reset(self) -> None:
        self.phase = Phase.APPROACH
        self._rest_top = 0.0
        self._offset = np.zeros(2)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = observation.decode(obs)
        q = o["joint_pos"]
        face = o["magnet_pos"]
        top = face + o["cylinder_from_magnet"]
        cyl = o["cylinder_pos"]
        target = o["target_pos"]
        if self.phase == Phase.APPROACH and self._rest_top == 0.0:
            self._rest_top = float(top[2])
        goal, magnet = self._goal(face, top, cyl, target)
        step = goal - face
        norm = float(np.linalg.norm(step))
        if norm > self.max_step:
            goal = face + step * (self.max_step / norm)
        q_goal = inverse_kinematics(self.geometry, goal)
        rates = np.clip(self.gain * (q_goal - q) / self.max_rate, -1.0, 1.0)
        if self.phase == Phase.RELEASE:
            rates = np.zeros(4)
        return np.append(rates, 1.0 if magnet else -1.0).astype(np.float32)

    def _goal(
        self, face: np.ndarray, top: np.ndarray, cyl: np.ndarray, target: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """Advance the phase machine and return the face goal and the magnet command."""
        gap = top - face
        carry_z = self._rest_top + self.carry_lift
        if self.phase == Phase.APPROACH:
            goal = np.array([top[0], top[1], top[2] + self.hover])
            if np.linalg.norm(goal - face) < 0.006:
                self.phase = Phase.DESCEND
        if self.phase == Phase.DESCEND:
            goal = np.array([top[0], top[1], top[2] - 0.004])
            if np.linalg.norm(gap) < 0.003:
                self.phase = Phase.LIFT
            return goal, bool(np.linalg.norm(gap) < 0.008)
        if self.phase == Phase.LIFT:
            goal = np.array([face[0], face[1], carry_z])
            if top[2] - self._rest_top > 0.7 * self.carry_lift:
                self._offset = face[:2] - cyl[:2]
                self.phase = Phase.CARRY
        if self.phase == Phase.CARRY:
            self._offset = 0.7 * self._offset + 0.3 * (face[:2] - cyl[:2])
            xy = target + self._offset
            goal = np.array([xy[0], xy[1], carry_z])
            if np.linalg.norm(target - cyl[:2]) < 0.003 and abs(face[2] - carry_z) < 0.01:
                self.phase = Phase.LOWER
        if self.phase == Phase.LOWER:
            xy = target + self._offset
            goal = np.array([xy[0], xy[1], self._rest_top - 0.002])
            if top[2] - self._rest_top < 0.0015:
                self.phase = Phase.RELEASE
        if self.phase == Phase.RELEASE:
            return face.copy(), False
        return goal, self.phase != Phase.APPROACH


def run_episode(env: gym.Env, controller: ScriptedController, seed: int) -> dict[str, float]:
    """Run one episode; return success, steps and final cylinder->target error (mm)."""
    obs, info = env.reset(seed=seed)
    controller.reset()
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(controller(obs))
        steps += 1
    return {
        "success": float(info["is_success"]),
        "steps": float(steps),
        "error_mm": 1000.0 * float(info["r4"]),
    }


def main(argv: Sequence[str] | None = None) -> int:
    from arm.env import ArmRelocateEnv
    from arm.tasks import DEFAULT_DISTRIBUTION, DISTRIBUTION_NAMES, TASK_NAMES, get_task

    parser = CliParser(prog="python -m arm.scripted", description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="all",
                        help=f"one of {', '.join(TASK_NAMES)} (either case) or 'all'")
    parser.add_argument("--episodes", type=positive_int, default=50, help="at least 1")
    parser.add_argument("--seed", type=seed_int, default=0,
                        help="first seed (>= 0); episodes use seed+i")
    parser.add_argument("--distribution", choices=DISTRIBUTION_NAMES,
                        default=DEFAULT_DISTRIBUTION, help="start and target distribution")
    parser.add_argument("--steps", type=positive_int, default=50, help="episode length")
    args = parser.parse_args(argv)
    try:
        names = TASK_NAMES if args.task.lower() == "all" else (get_task(args.task).name,)
    except ValueError as exc:
        parser.error(str(exc))
    controller = ScriptedController()
    for name in names:
        env = ArmRelocateEnv(task=name, distribution=args.distribution,
                             episode_steps=args.steps)
        runs = [run_episode(env, controller, args.seed + i) for i in range(args.episodes)]
        ok = sum(r["success"] for r in runs)
        steps = [r["steps"] for r in runs if r["success"]]
        errors = [r["error_mm"] for r in runs]
        print(
            f"task {name}: {int(ok)}/{len(runs)} successes; "
            f"steps median {np.median(steps) if steps else float('nan'):.0f}; "
            f"final error mm median {np.median(errors):.1f} max {np.max(errors):.1f}"
        )
        env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
