"""The six relocation tasks of the paper (section V): where the cylinder starts and must end,
and the distributions an episode's start and target are drawn from around them."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np


@dataclass(frozen=True)
class Task:
    """A relocation task in the arm's base frame (metres, on the table surface).

    Attributes:
        name: one-letter task name used in the paper's Table I.
        start: initial (x, y) of the cylinder centre.
        target: (x, y) where the cylinder centre must come to rest.
    """

    name: str
    start: tuple[float, float]
    target: tuple[float, float]

    @property
    def start_xy(self) -> np.ndarray:
        return np.array(self.start, dtype=np.float64)

    @property
    def target_xy(self) -> np.ndarray:
        return np.array(self.target, dtype=np.float64)


def _mm(x: float, y: float) -> tuple[float, float]:
    return (x / 1000.0, y / 1000.0)


#: The paper's section V: initial -> target position in mm, base frame.
TASKS: dict[str, Task] = {
    "A": Task("A", _mm(200, 0), _mm(200, 100)),
    "B": Task("B", _mm(200, 0), _mm(100, 100)),
    "C": Task("C", _mm(100, 0), _mm(100, 50)),
    "D": Task("D", _mm(100, 50), _mm(100, 0)),
    "E": Task("E", _mm(100, 0), _mm(50, 50)),
    "F": Task("F", _mm(50, 50), _mm(100, 0)),
}

TASK_NAMES: tuple[str, ...] = tuple(TASKS)


T = TypeVar("T")


def _lookup(name: object, table: dict[str, T], fold: Callable[[str], str], error: str) -> T:
    """``table[fold(name.strip())]``, or a ValueError with ``error`` for anything else."""
    if not isinstance(name, str) or fold(name.strip()) not in table:
        raise ValueError(error)
    return table[fold(name.strip())]


def get_task(name: str | Task) -> Task:
    """Look a task up by name (case-insensitive); a :class:`Task` is passed through.

    Raises:
        ValueError: naming the allowed tasks, if ``name`` is not one of them.
    """
    if isinstance(name, Task):
        return name
    return _lookup(name, TASKS, str.upper, f"unknown task {name!r}; allowed tasks are "
                   f"{', '.join(TASK_NAMES)}")


@dataclass(frozen=True)
class StartDistribution:
    """How ``reset(seed=...)`` draws an episode around a task's nominal start and target.

    Every joint starts uniform in ``HOME_POSE +- joint_half_width``; the cylinder's start and
    the target are uniform over the square ``nominal +- half_width`` (x and y) intersected
    with the reachable ring ``reach`` around the base axis, the target also at least
    ``min_separation`` from the start (rejection sampling, so the draws follow the episode's
    seed). A half-width of 0 is the nominal point itself, with nothing drawn.

    Attributes:
        name: the distribution's name (the env keyword ``distribution=``).
        joint_half_width: rad.
        start_half_width: m, of the cylinder's start square.
        target_half_width: m, of the target's square.
        reach: (min, max) distance (m) of the cylinder's centre from the base axis: the
            magnet reaches 62-235 mm at the heights of a carry with every joint inside +-85
            degrees (docs/arm.md, *Start and target distributions*).
        min_separation: m, the least start-to-target distance (the success radius is 10 mm).
    """

    name: str
    joint_half_width: float
    start_half_width: float
    target_half_width: float
    reach: tuple[float, float] = (0.070, 0.230)
    min_separation: float = 0.030

    def reachable(self, xy: np.ndarray) -> bool:
        return self.reach[0] <= math.hypot(float(xy[0]), float(xy[1])) <= self.reach[1]


#: ``wide`` (the default) tests a policy: starts and targets over +-15 mm squares, the
#: arm's start pose over +-0.1 rad per joint. ``paper`` is the paper's tasks as first built
#: here: the cylinder within +-3 mm of the nominal start (no reach rule: task F's start is
#: 70.7 mm from the axis), the nominal target, +-0.02 rad.
DISTRIBUTIONS: dict[str, StartDistribution] = {
    "wide": StartDistribution("wide", joint_half_width=0.1, start_half_width=0.015,
                              target_half_width=0.015),
    "paper": StartDistribution("paper", joint_half_width=0.02, start_half_width=0.003,
                               target_half_width=0.0, reach=(0.0, math.inf),
                               min_separation=0.0),
}
DEFAULT_DISTRIBUTION = "wide"
DISTRIBUTION_NAMES: tuple[str, ...] = tuple(DISTRIBUTIONS)
_MAX_DRAWS = 1000  # rejection sampling gives up after this many (a badly made distribution)


def get_distribution(name: str | StartDistribution) -> StartDistribution:
    """A distribution by name; a :class:`StartDistribution` is passed through.

    Raises:
        ValueError: naming the allowed distributions, if ``name`` is not one of them.
    """
    if isinstance(name, StartDistribution):
        return name
    return _lookup(name, DISTRIBUTIONS, str.lower, f"unknown start distribution {name!r}; "
                   f"allowed: {', '.join(DISTRIBUTION_NAMES)}")


def draw_point(rng: np.random.Generator, centre: np.ndarray, half_width: float,
               accept: Callable[[np.ndarray], bool]) -> np.ndarray:
    """A point uniform over the square ``centre +- half_width`` where ``accept`` holds
    (``centre`` itself, drawing nothing, when ``half_width`` is 0).

    Raises:
        ValueError: if no accepted point turns up in :data:`_MAX_DRAWS` draws.
    """
    if half_width == 0:
        return np.array(centre, dtype=np.float64)
    for _ in range(_MAX_DRAWS):
        xy = centre + rng.uniform(-half_width, half_width, 2)
        if accept(xy):
            return xy
    raise ValueError(f"no acceptable point within +-{half_width * 1000:g} mm of "
                     f"{np.round(np.asarray(centre) * 1000, 1).tolist()} mm in {_MAX_DRAWS} draws")


def draw_start(task: Task, dist: StartDistribution,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The cylinder's start and the target of one episode, in that order from ``rng``."""
    start = draw_point(rng, task.start_xy, dist.start_half_width, dist.reachable)
    target = draw_point(
        rng, task.target_xy, dist.target_half_width,
        lambda xy: dist.reachable(xy) and float(np.linalg.norm(xy - start)) >=
        dist.min_separation)
    return start, target
