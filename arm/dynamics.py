"""Dynamics a real arm gets wrong: per-episode randomisation and a held-out "real arm".

The simulated arm (``arm.xml``) has one set of dynamics: hobby-servo values that were never
measured on the paper's arm. :class:`Dynamics` describes another arm as multiples of the
model's values (masses, friction, magnet, servo loop, damping) plus what the model does not
have at all (actuation latency, a servo deadband, sensor noise and quantisation, start-pose
noise). :class:`DynamicsRanges` draws one per episode (domain randomisation);
:data:`REAL_PROXY` is a fixed arm that no training run sees and no tuning may look at, so a
policy's success there is a transfer gap measured on dynamics it never met.

Everything is off by default: ``ArmRelocateEnv(dynamics=None)`` (or ``"nominal"``) is the
model as it is, and draws nothing from the episode's random stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import mujoco
import numpy as np

from arm.model import ModelIndex

#: The fields of :class:`Dynamics` that are whole numbers (the others are reals).
WHOLE_FIELDS = ("latency", "joint_bits")


@dataclass(frozen=True)
class Dynamics:
    """One arm's dynamics. Scales multiply the model's nominal values; the rest are absolute.

    Attributes:
        cylinder_mass: x the iron cylinder's mass and inertia.
        link_mass: x the arm links' masses and inertias (heavier links, a heavier magnet).
        friction: x the sliding friction of every geom (table, cylinder, magnet face).
        magnet_gain: x the electromagnet's pull (the adhesion actuator's gain).
        magnet_gap: x the face's contact gap: how far across the air gap the magnet pulls.
        servo_kp: x the servos' position-loop gain (a softer or stiffer servo).
        rate_limit: x the servos' rate limit: a full command moves the joint this much slower.
        deadband: servo commands below this fraction of the rate limit do nothing.
        damping: x the joints' damping.
        latency: control steps between a command and its execution (0: the same step).
        obs_noise: standard deviation of Gaussian noise on the observed joint angles (rad)
            and cylinder position (m).
        joint_bits: resolution of the joint sensors over each joint's range (0: exact).
        start_noise: extra half-width (m) of the uniform noise on the cylinder's start x, y.
    """

    cylinder_mass: float = 1.0
    link_mass: float = 1.0
    friction: float = 1.0
    magnet_gain: float = 1.0
    magnet_gap: float = 1.0
    servo_kp: float = 1.0
    rate_limit: float = 1.0
    deadband: float = 0.0
    damping: float = 1.0
    latency: int = 0
    obs_noise: float = 0.0
    joint_bits: int = 0
    start_noise: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in WHOLE_FIELDS:
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                    raise ValueError(f"dynamics {f.name} must be a whole number >= 0, "
                                     f"got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not math.isfinite(value):
                raise ValueError(f"dynamics {f.name} must be a finite number, got {value!r}")
            if f.name in ("deadband", "obs_noise", "start_noise"):
                if value < 0 or (f.name == "deadband" and value >= 1):
                    allowed = "in [0, 1)" if f.name == "deadband" else ">= 0"
                    raise ValueError(f"dynamics {f.name} must be {allowed}, got {value!r}")
            elif value <= 0:
                raise ValueError(f"dynamics {f.name} is a scale and must be > 0, got {value!r}")
        if self.joint_bits and self.joint_bits < 4:
            raise ValueError(f"dynamics joint_bits must be 0 (exact) or >= 4, "
                             f"got {self.joint_bits}")

    @property
    def is_nominal(self) -> bool:
        return self == NOMINAL


#: The model as it is.
NOMINAL = Dynamics()


@dataclass(frozen=True)
class DynamicsRanges:
    """Per-episode domain randomisation: each field's ``(low, high)``, drawn uniformly (the
    latency and the sensor bits as whole numbers, both ends included). The defaults are
    what docs/sim-to-real.md argues for the paper's miniature arm (hobby servos, a 3D-printed
    arm, a small electromagnet and a steel cylinder)."""

    cylinder_mass: tuple[float, float] = (0.8, 1.25)
    link_mass: tuple[float, float] = (0.85, 1.3)
    friction: tuple[float, float] = (0.6, 1.4)
    magnet_gain: tuple[float, float] = (0.7, 1.15)
    magnet_gap: tuple[float, float] = (0.7, 1.2)
    servo_kp: tuple[float, float] = (0.6, 1.3)
    rate_limit: tuple[float, float] = (0.8, 1.05)
    deadband: tuple[float, float] = (0.0, 0.05)
    damping: tuple[float, float] = (0.5, 2.5)
    latency: tuple[int, int] = (0, 2)
    obs_noise: tuple[float, float] = (0.0, 0.002)
    joint_bits: tuple[int, int] = (10, 12)
    start_noise: tuple[float, float] = (0.0, 0.003)

    def __post_init__(self) -> None:
        for f in fields(self):
            lo, hi = getattr(self, f.name)
            if hi < lo:
                raise ValueError(f"randomisation range {f.name} = ({lo}, {hi}): low above high")
            Dynamics(**{f.name: lo})  # both ends must be valid dynamics
            Dynamics(**{f.name: hi})

    def sample(self, rng: np.random.Generator) -> Dynamics:
        """One arm, drawn from ``rng`` (always the same number of draws, in field order)."""
        values = {}
        for f in fields(self):
            lo, hi = getattr(self, f.name)
            if f.name in WHOLE_FIELDS:
                values[f.name] = int(rng.integers(lo, hi + 1))
            else:
                values[f.name] = float(rng.uniform(lo, hi))
        return Dynamics(**values)


#: The held-out "real arm": heavier links and cylinder, a weaker and shorter-reaching magnet,
#: softer and slower servos with a deadband, one control step of latency, noisy 10-bit joint
#: sensors. Fixed, so every evaluation on it meets the same arm.
REAL_PROXY = Dynamics(cylinder_mass=1.15, link_mass=1.25, friction=0.8, magnet_gain=0.8,
                      magnet_gap=0.8, servo_kp=0.75, rate_limit=0.9, deadband=0.03,
                      damping=1.6, latency=1, obs_noise=0.001, joint_bits=10,
                      start_noise=0.002)

#: ``dynamics=`` names the environment and the CLIs accept.
DYNAMICS_NAMES = ("nominal", "randomized", "real-proxy")


def resolve(dynamics: str | Dynamics | DynamicsRanges | None) -> Dynamics | DynamicsRanges:
    """A name (:data:`DYNAMICS_NAMES`), an arm or ranges, as an arm or ranges."""
    if dynamics is None or dynamics == "nominal":
        return NOMINAL
    if dynamics == "randomized":
        return DynamicsRanges()
    if dynamics == "real-proxy":
        return REAL_PROXY
    if isinstance(dynamics, (Dynamics, DynamicsRanges)):
        return dynamics
    raise ValueError(f"dynamics must be one of {', '.join(DYNAMICS_NAMES)} (or a Dynamics or "
                     f"DynamicsRanges), got {dynamics!r}")


@dataclass(frozen=True)
class NominalModel:
    """The model's values that :func:`apply` scales, read once from a fresh model."""

    body_mass: np.ndarray
    body_inertia: np.ndarray
    geom_friction: np.ndarray
    geom_gap: np.ndarray
    actuator_gainprm: np.ndarray
    actuator_biasprm: np.ndarray
    dof_damping: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel) -> NominalModel:
        return cls(model.body_mass.copy(), model.body_inertia.copy(),
                   model.geom_friction.copy(), model.geom_gap.copy(),
                   model.actuator_gainprm.copy(), model.actuator_biasprm.copy(),
                   model.dof_damping.copy())


def apply(model: mujoco.MjModel, nominal: NominalModel, ix: ModelIndex, dyn: Dynamics) -> None:
    """Set ``model``'s physical parameters to ``dyn`` (from the nominal values, so draws do
    not compound). The effects outside the model (latency, deadband, the rate limit, sensing)
    are the environment's."""
    model.body_mass[:] = nominal.body_mass
    model.body_inertia[:] = nominal.body_inertia
    links = np.ones(model.nbody, dtype=bool)   # the arm's bodies: not the world, not the cylinder
    links[0] = False
    links[ix.body_cylinder] = False
    model.body_mass[links] *= dyn.link_mass
    model.body_inertia[links] *= dyn.link_mass
    model.body_mass[ix.body_cylinder] *= dyn.cylinder_mass
    model.body_inertia[ix.body_cylinder] *= dyn.cylinder_mass
    model.geom_friction[:] = nominal.geom_friction
    model.geom_friction[:, 0] *= dyn.friction
    model.geom_gap[:] = nominal.geom_gap
    face = model.geom_bodyid == ix.body_face
    model.geom_gap[face] *= dyn.magnet_gap
    model.actuator_gainprm[:] = nominal.actuator_gainprm
    model.actuator_biasprm[:] = nominal.actuator_biasprm
    model.actuator_gainprm[ix.ctrl_magnet, 0] *= dyn.magnet_gain
    # intvelocity: force = kp * (act - q) - kv * qdot, i.e. gainprm[0] = kp, biasprm[1] = -kp
    model.actuator_gainprm[ix.ctrl_arm, 0] *= dyn.servo_kp
    model.actuator_biasprm[ix.ctrl_arm, 1] *= dyn.servo_kp
    model.dof_damping[:] = nominal.dof_damping
    model.dof_damping[ix.qvel_arm] *= dyn.damping


def quantise_joints(q: np.ndarray, joint_range: np.ndarray, bits: int) -> np.ndarray:
    """Joint angles as a ``bits``-bit sensor over each joint's range reads them (the code's
    centre), clipped to the range."""
    lo, hi = joint_range[:, 0], joint_range[:, 1]
    step = (hi - lo) / (1 << bits)
    code = np.clip(np.floor((q - lo) / step), 0, (1 << bits) - 1)
    return lo + (code + 0.5) * step
