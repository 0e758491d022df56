"""A planning problem: a domain (one world) with a start and a goal state."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lego_core.domains.base import Domain


@dataclass(frozen=True, eq=False)
class Problem:
    domain: Domain
    start: np.ndarray
    goal: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float).reshape(self.domain.dim))
        object.__setattr__(self, "goal", np.asarray(self.goal, dtype=float).reshape(self.domain.dim))

    def condition(self, grid: int | None = None) -> np.ndarray:
        if grid is None:
            return self.domain.condition(self.start, self.goal)
        return self.domain.condition(self.start, self.goal, grid=grid)
