"""The six relocation tasks of the paper (section V): where the cylinder starts and must end."""

from __future__ import annotations

from dataclasses import dataclass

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


def get_task(name: str | Task) -> Task:
    """Look a task up by name (case-insensitive); a :class:`Task` is passed through.

    Raises:
        ValueError: naming the allowed tasks, if ``name`` is not one of them.
    """
    if isinstance(name, Task):
        return name
    if not isinstance(name, str) or name.strip().upper() not in TASKS:
        raise ValueError(f"unknown task {name!r}; allowed tasks are {', '.join(TASK_NAMES)}")
    return TASKS[name.strip().upper()]
