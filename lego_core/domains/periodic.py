"""Periodic coordinates of a configuration space (joint angles: a torus).

``Periodicity(origin, periods)``: coordinate i is periodic with period ``periods[i]`` (0: not
periodic), its canonical interval ``[origin[i], origin[i] + periods[i])``. A domain that has one
exposes it as ``Domain.periodicity`` (None: Euclidean space); ``difference`` is the short way
round, ``wrap`` maps states into the canonical intervals. The roadmap's neighbour index on such a
space is ``graphs.periodic.PeriodicKDTree``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Periodicity:
    origin: np.ndarray  # (d,) start of each periodic coordinate's canonical interval
    periods: np.ndarray  # (d,) period of each coordinate, 0 where it is not periodic

    def __post_init__(self):
        origin = np.asarray(self.origin, dtype=float).ravel()
        periods = np.asarray(self.periods, dtype=float).ravel()
        if origin.shape != periods.shape:
            raise ValueError(f"origin and periods need one entry per coordinate, got {origin.shape} and {periods.shape}")
        if np.any(periods < 0) or not np.all(np.isfinite(periods)):
            raise ValueError(f"periods must be finite and >= 0 (0: not periodic), got {periods.tolist()}")
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "periods", periods)

    @property
    def mask(self) -> np.ndarray:
        return self.periods > 0

    def difference(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The shortest displacement from a to b: periodic coordinates wrapped into [-L/2, L/2)."""
        d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        m = self.mask
        if m.any():
            half = self.periods[m] / 2
            d[..., m] = np.mod(d[..., m] + half, self.periods[m]) - half
        return d

    def wrap(self, states: np.ndarray) -> np.ndarray:
        """States with periodic coordinates mapped into their canonical interval."""
        s = np.array(states, dtype=float)
        m = self.mask
        if m.any():
            o, p = self.origin[m], self.periods[m]
            w = np.mod(s[..., m] - o, p)
            s[..., m] = np.where(w >= p, 0.0, w) + o  # mod can round up to exactly p
        return s


@dataclass(frozen=True)
class SpaceComponent:
    """One factor of a C-space as a product: ``"real"`` (a box of the coordinates ``indices``) or
    ``"so2"`` (one angle in [-pi, pi), the short way round). What an OMPL peer builds its compound
    state space from (``bench.peers``)."""

    kind: str
    indices: tuple[int, ...]


def space_components(dim: int, periodicity: Periodicity | None) -> tuple[SpaceComponent, ...]:
    """The C-space as a product, in coordinate order: runs of non-periodic coordinates are one
    ``real`` factor each, every periodic one an ``so2`` factor. Periodic coordinates must be angles
    ([-pi, pi), period 2 pi): SO(2) is the only circle OMPL offers."""
    if periodicity is None or not periodicity.mask.any():
        return (SpaceComponent("real", tuple(range(dim))),)
    if len(periodicity.periods) != dim:
        raise ValueError(f"periodicity has {len(periodicity.periods)} coordinates, the space {dim}")
    out: list[SpaceComponent] = []
    run: list[int] = []
    for i in range(dim):
        if periodicity.periods[i] == 0:
            run.append(i)
            continue
        if not (np.isclose(periodicity.periods[i], 2 * np.pi) and np.isclose(periodicity.origin[i], -np.pi)):
            raise ValueError(f"coordinate {i} is periodic in [{periodicity.origin[i]}, "
                             f"{periodicity.origin[i] + periodicity.periods[i]}): only angles in [-pi, pi) map to SO(2)")
        if run:
            out.append(SpaceComponent("real", tuple(run)))
            run = []
        out.append(SpaceComponent("so2", (i,)))
    if run:
        out.append(SpaceComponent("real", tuple(run)))
    return tuple(out)
