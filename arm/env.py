"""``ArmRelocateEnv``: the Gymnasium environment around the MuJoCo arm model.

One control step lasts ``1 / control_hz`` seconds of simulated time (10 Hz by default, as the
prototype recommends for credit assignment) and runs the physics with the model's 6.25 ms timestep
(16 physics steps per control step).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from arm import dynamics as dyn_mod
from arm import observation
from arm.dynamics import Dynamics, DynamicsRanges
from arm.model import ModelIndex, load_model
from arm.reward import (
    COS_UPRIGHT,
    REST_HEIGHT_TOL,
    REST_SPEED,
    RewardInputs,
    RewardTerms,
    RewardWeights,
    compute_reward,
)
from arm.tasks import (
    DEFAULT_DISTRIBUTION,
    StartDistribution,
    Task,
    draw_start,
    get_distribution,
    get_task,
)

#: The action: servo-rate commands for yaw, shoulder, elbow and wrist (indices 0..3), then the
#: magnet command at this index (on when > 0).
MAGNET_ACTION = 4
ACTION_SIZE = MAGNET_ACTION + 1

#: Initial joint angles (rad): upper arm vertical, forearm horizontal, magnet pointing down, which
#: puts the magnet face 146 mm above the table at x = 120 mm.
HOME_POSE = np.zeros(4)

# Physics steps run at reset (arm held by its servos) so the cylinder settles into the table.
_SETTLE_STEPS = 48

_S_QPOS = observation.SLICES["joint_pos"]
_S_QVEL = observation.SLICES["joint_vel"]
_S_MAG = observation.SLICES["magnet_on"]
_S_FACE = observation.SLICES["magnet_pos"]
_S_CYL = observation.SLICES["cylinder_pos"]
_S_TGT = observation.SLICES["target_pos"]
_S_GAP = observation.SLICES["cylinder_from_magnet"]
_S_TGT_CYL = observation.SLICES["target_from_cylinder"]
_S_CARRIED = observation.SLICES["carried"]


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _is_real(value: object) -> bool:
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool)


class ArmRelocateEnv(gym.Env[np.ndarray, np.ndarray]):
    """Relocate the iron cylinder of ``task`` with the 4-DoF electromagnet arm.

    Action (5 values in [-1, 1], clipped): four servo rates as fractions of the servo's rate limit
    (1 rad/s) for yaw, shoulder, elbow and wrist, and the magnet command (on when > 0).

    Observation: ``observation.OBS_SIZE`` float32 values, laid out in ``observation.FIELDS``.

    Episodes terminate on success (see :func:`arm.reward.is_success`) and are truncated after
    ``episode_steps`` control steps.  ``info`` carries eq. (1)'s components ``r1..r4``, its plain
    value ``eq1``, the shaping terms, ``is_success``, ``carried`` and ``task``; after a step
    also ``executed_action`` (:func:`executed_action`: the magnet command as executed, +-1).

    Args:
        task: task name ``"A"``..``"F"`` (or a :class:`arm.tasks.Task`).
        distribution: where episodes start and end: ``"wide"`` (default; start and target
            over +-15 mm, joints +-0.1 rad), ``"paper"`` (the paper's exact tasks: +-3 mm,
            the nominal target, +-0.02 rad), or a :class:`arm.tasks.StartDistribution`.
        render_mode: ``None`` or ``"rgb_array"``.
        control_hz: control rate; must divide the 160 Hz physics rate (e.g. 10, 20, 40 Hz).
        episode_steps: time limit in control steps.
        pose_noise: half-width (rad) of the uniform noise on the initial joint angles
            (``None``: the distribution's).
        position_noise: half-width (m) of the uniform noise on the cylinder's initial x and y
            (``None``: the distribution's).
        weights: reward weights and thresholds.
        width, height: rendered image size in pixels.
        dynamics: the arm's dynamics (``arm.dynamics``): ``None`` or ``"nominal"`` (the model
            as it is; default), ``"randomized"`` (a new arm each episode, drawn from the
            default :class:`arm.dynamics.DynamicsRanges` after the start state, so the same
            seed gives the same starts), ``"real-proxy"`` (the held-out arm), or a
            :class:`arm.dynamics.Dynamics` / :class:`arm.dynamics.DynamicsRanges`. The arm of
            the current episode is ``self.arm``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        task: str | Task = "A",
        render_mode: str | None = None,
        control_hz: float = 10.0,
        episode_steps: int = 50,
        pose_noise: float | None = None,
        position_noise: float | None = None,
        weights: RewardWeights | None = None,
        width: int = 480,
        height: int = 360,
        distribution: str | StartDistribution = DEFAULT_DISTRIBUTION,
        dynamics: str | Dynamics | DynamicsRanges | None = None,
    ) -> None:
        self.task = get_task(task)
        self.dynamics = dyn_mod.resolve(dynamics)
        dist = get_distribution(distribution)
        if pose_noise is None:
            pose_noise = dist.joint_half_width
        if position_noise is None:
            position_noise = dist.start_half_width
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not _is_int(episode_steps) or episode_steps < 1:
            raise ValueError(f"episode_steps must be a whole number >= 1, got {episode_steps!r}")
        for name, value in (("pose_noise", pose_noise), ("position_noise", position_noise)):
            if not _is_real(value) or not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not _is_real(control_hz) or not math.isfinite(control_hz) or control_hz <= 0:
            raise ValueError(f"control_hz must be a finite number > 0, got {control_hz!r}")
        for name, value in (("width", width), ("height", height)):
            if not _is_int(value) or value < 1:
                raise ValueError(f"{name} must be a whole number of pixels >= 1, got {value!r}")
        self.render_mode = render_mode
        self.weights = weights or RewardWeights()
        self.model = load_model()
        self.data = mujoco.MjData(self.model)
        self.index = ModelIndex.from_model(self.model)
        self._nominal = dyn_mod.NominalModel.of(self.model)
        self.arm: Dynamics = dyn_mod.NOMINAL
        self._pending: list[np.ndarray] = []   # commands not yet executed (latency)
        substeps = 1.0 / (control_hz * self.model.opt.timestep)
        if control_hz <= 0 or abs(substeps - round(substeps)) > 1e-9:
            raise ValueError(
                f"control_hz must divide the physics rate {1 / self.model.opt.timestep:g} Hz, "
                f"got {control_hz}"
            )
        self.substeps = int(round(substeps))
        self.control_hz = float(control_hz)
        self.episode_steps = int(episode_steps)
        self.pose_noise = float(pose_noise)
        self.position_noise = float(position_noise)
        self.distribution = replace(dist, joint_half_width=self.pose_noise,
                                    start_half_width=self.position_noise)
        self.metadata = {**self.metadata, "render_fps": int(round(control_hz))}
        self._width, self._height = width, height
        self._renderer: mujoco.Renderer | None = None
        self._target = self.task.target_xy
        self._start = self.task.start_xy
        self._obs_buffer = np.zeros(observation.OBS_SIZE)
        self.model.site_pos[self.index.site_target, :2] = self._target
        self.action_space = gym.spaces.Box(-1.0, 1.0, (ACTION_SIZE,), np.float32)
        limit = observation.OBS_LIMIT
        self.observation_space = gym.spaces.Box(-limit, limit, (observation.OBS_SIZE,), np.float32)
        self._steps = 0
        self._carried = False
        self._rest_height = self.index.cylinder_half_height
        self._place_initial = 0.0
        self._inputs: RewardInputs | None = None  # what the last step's reward was made of

    # ------------------------------------------------------------------ Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        m, d, ix = self.model, self.data, self.index
        mujoco.mj_resetData(m, d)
        q0 = HOME_POSE + self.np_random.uniform(-self.pose_noise, self.pose_noise, 4)
        d.qpos[ix.qpos_arm] = q0
        xy, self._target = draw_start(self.task, self.distribution, self.np_random)
        m.site_pos[ix.site_target, :2] = self._target
        yaw = self.np_random.uniform(-math.pi, math.pi)
        # the episode's arm: drawn after the start state (nothing is drawn for a fixed arm)
        if isinstance(self.dynamics, DynamicsRanges):
            self.arm = self.dynamics.sample(self.np_random)
        else:
            self.arm = self.dynamics
        if self.arm.start_noise > 0:
            s = self.arm.start_noise
            xy = xy + self.np_random.uniform(-s, s, 2)
        dyn_mod.apply(m, self._nominal, ix, self.arm)
        if not self.arm.is_nominal:
            # the model's derived constants (subtree masses, inverse weights) follow the new
            # masses; mj_setConst uses the data as scratch, so the start pose is set again
            mujoco.mj_setConst(m, d)
            mujoco.mj_resetData(m, d)
            d.qpos[ix.qpos_arm] = q0
        self._pending = []
        self._start = xy
        c = ix.qpos_cylinder
        d.qpos[c : c + 3] = (xy[0], xy[1], ix.cylinder_half_height)
        d.qpos[c + 3 : c + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        # mj_resetData zeroes act; the intvelocity set-points must start at the joint angles.
        d.act[ix.act_arm] = q0
        d.ctrl[:] = 0.0
        mujoco.mj_step(m, d, nstep=_SETTLE_STEPS)  # let the cylinder settle on the table
        self._rest_height = float(d.xpos[ix.body_cylinder, 2])
        # The stage-0 place cost is the task's nominal start distance, not the randomised one:
        # the reward must be a function of what the policy observes (and the task).
        self._place_initial = float(np.linalg.norm(self.task.target_xy - self.task.start_xy))
        self._carried = False
        self._steps = 0
        obs, terms = self._measure()
        return obs, self._info(terms)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = validate_action(action)
        d, ix, arm = self.data, self.index, self.arm
        run = a
        if arm.latency:
            # the command executed now is the one of `latency` steps ago (none yet: hold still,
            # magnet off)
            self._pending.append(a)
            run = (self._pending.pop(0) if len(self._pending) > arm.latency
                   else np.zeros(ACTION_SIZE))
        rates = run[:MAGNET_ACTION]
        if arm.deadband > 0:
            rates = np.where(np.abs(rates) < arm.deadband, 0.0, rates)
        d.ctrl[ix.ctrl_arm] = rates * (ix.max_rate * arm.rate_limit)
        d.ctrl[ix.ctrl_magnet] = 1.0 if run[MAGNET_ACTION] > 0.0 else 0.0
        mujoco.mj_step(self.model, d, nstep=self.substeps)
        self._steps += 1
        obs, terms = self._measure()
        truncated = self._steps >= self.episode_steps and not terms.is_success
        info = self._info(terms)
        info["executed_action"] = _with_binary_magnet(a)
        return obs, terms.reward, terms.is_success, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            try:
                self._renderer = mujoco.Renderer(self.model, self._height, self._width)
            except mujoco.FatalError as exc:
                raise RuntimeError(
                    "offscreen rendering failed; set MUJOCO_GL=egl (or osmesa, which needs "
                    "Debian's libosmesa6) before mujoco is first imported"
                ) from exc
        self._renderer.update_scene(self.data, camera="overview")
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ helpers
    @property
    def magnet_on(self) -> bool:
        return bool(self.data.ctrl[self.index.ctrl_magnet] > 0.5)

    def cylinder_position(self) -> np.ndarray:
        return self.data.xpos[self.index.body_cylinder].copy()

    def start_position(self) -> np.ndarray:
        """Where this episode put the cylinder's centre (x, y) before it settled."""
        return self._start.copy()

    def target_position(self) -> np.ndarray:
        """The episode's target (x, y) for the cylinder's centre."""
        return self._target.copy()

    def magnet_position(self) -> np.ndarray:
        return self.data.site_xpos[self.index.site_magnet].copy()

    def _cylinder_top(self) -> np.ndarray:
        d, ix = self.data, self.index
        return d.xpos[ix.body_cylinder] + ix.cylinder_half_height * d.xmat[ix.body_cylinder, 2::3]

    def _place_distance(self) -> float:
        xy = self.data.xpos[self.index.body_cylinder, :2]
        return math.hypot(xy[0] - self._target[0], xy[1] - self._target[1])

    def _measure(self) -> tuple[np.ndarray, RewardTerms]:
        """Observation and reward terms of the current state (one pass over mjData)."""
        d, ix, w = self.data, self.index, self.weights
        face = d.site_xpos[ix.site_magnet]
        cyl = d.xpos[ix.body_cylinder]
        top = self._cylinder_top()
        gap = top - face
        reach = math.sqrt(float(gap @ gap))
        # The magnet points along the site's -z axis; its inclination from straight down:
        tilt = math.acos(min(1.0, max(-1.0, float(d.site_xmat[ix.site_magnet, 8]))))
        lift = float(cyl[2]) - self._rest_height
        v = d.qvel[ix.qvel_cylinder : ix.qvel_cylinder + 3]
        upright = float(d.xmat[ix.body_cylinder, 8]) > COS_UPRIGHT
        resting = abs(lift) < REST_HEIGHT_TOL and upright and float(v @ v) < REST_SPEED**2
        magnet_on = bool(d.ctrl[ix.ctrl_magnet] > 0.5)
        place = self._place_distance()
        held = magnet_on and reach < w.close_distance
        if not self._carried and held:
            self._carried = lift >= w.carried_height
        elif self._carried and not held and place > w.carried_keep_radius and (
            lift < w.carried_height and float(v @ v) < REST_SPEED**2
        ):
            # Let go and lying still away from the target (upright or not): carrying must
            # start over, so lift-drop-push does not count as carrying it to the target.
            self._carried = False
        self._inputs = RewardInputs(
            reach=reach,
            tilt=tilt,
            place=place,
            place_initial=self._place_initial,
            lift=lift,
            carried=self._carried,
            resting=resting,
            magnet_on=magnet_on,
        )
        terms = compute_reward(self._inputs, w)
        buf = self._obs_buffer
        # what the sensors see: the joints and the cylinder (and so its gap to the magnet)
        q, seen, seen_gap, arm = d.qpos[ix.qpos_arm], cyl, gap, self.arm
        if arm.obs_noise > 0:
            q = q + self.np_random.normal(0.0, arm.obs_noise, 4)
            err = self.np_random.normal(0.0, arm.obs_noise, 3)
            seen, seen_gap = cyl + err, gap + err
        if arm.joint_bits:
            q = dyn_mod.quantise_joints(q, ix.joint_range, arm.joint_bits)
        buf[_S_QPOS] = q
        buf[_S_QVEL] = d.qvel[ix.qvel_arm]
        buf[_S_MAG] = 1.0 if magnet_on else -1.0
        buf[_S_FACE] = face
        buf[_S_CYL] = seen
        buf[_S_TGT] = self._target
        buf[_S_GAP] = seen_gap
        buf[_S_TGT_CYL] = self._target - seen[:2]
        buf[_S_CARRIED] = 1.0 if self._carried else -1.0
        return observation.scale(buf), terms

    def _info(self, terms: RewardTerms) -> dict[str, Any]:
        info: dict[str, Any] = terms.as_info()
        info["carried"] = self._carried
        info["task"] = self.task.name
        return info


def executed_action(action: np.ndarray) -> np.ndarray:
    """The action as the arm executes it: clipped to [-1, 1], the magnet command as exactly
    +1 (on) or -1 (off).

    Every magnet command of one sign does the same thing, so this is the same transition as
    ``action``; an agent that stores it learns Q only at the two commands the arm really has.
    """
    return _with_binary_magnet(validate_action(action))


def _with_binary_magnet(a: np.ndarray) -> np.ndarray:
    out = a.copy()
    out[MAGNET_ACTION] = 1.0 if out[MAGNET_ACTION] > 0.0 else -1.0
    return out


def validate_action(action: np.ndarray) -> np.ndarray:
    """Return ``action`` as a float64 array clipped to [-1, 1].

    Raises:
        ValueError: if it does not have shape (5,) or holds NaN / infinity.
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_SIZE,):
        raise ValueError(
            f"action must have shape ({ACTION_SIZE},) [4 servo rates and the magnet command], "
            f"got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite (no NaN or infinity), got {a.tolist()}")
    return np.clip(a, -1.0, 1.0)
