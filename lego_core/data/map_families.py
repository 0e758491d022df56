"""Generated training maps: the ``genmap`` dataset domain (``lego-dataset --domain genmap``).

World i of a ``genmap`` dataset is one map drawn from its world seed (``data.problems.world_seed``
of the master seed and i): a generator family of ``domains.map_generators`` (maze, rooms, cave,
office, warehouse, hall, in turn by world index so every family is equally present), a robot
radius, a map resolution and the family's sizes, with a partly unknown border half of the time.
So a dataset is reproducible from (master seed, world count) and a test set with another master
seed holds other maps (the world seeds are SeedSequence hashes of (seed, i)).

Why the sizes are chosen in robot radii: what makes a place a bottleneck for LEGO is a passage
little wider than the robot, so corridors, doors and aisles are drawn as multiples of the robot
radius (a "design cell" of 0.6-1.0 radii), the map is ``design_cells`` of them across, and the
grid is then resampled (nearest cell) to the map resolution. The resolution is drawn in
[0.025, 0.1] m but not finer than ``MAX_SIDE_CELLS`` across the map (keeps generation time per
problem bounded; a large radius then goes with the coarser resolutions).

The entry is registered with ``domains.registry`` when ``lego_core.data`` is imported (a
data-only plug-in: nothing else in the code base names it).
"""
from __future__ import annotations

import numpy as np

from lego_core.domains import map_generators as mg
from lego_core.domains.registry import DomainEntry, register

NAME = "genmap"
FAMILIES = ("maze", "rooms", "cave", "office", "warehouse", "hall")
#: The recorded configuration of a genmap dataset: the ranges world seeds are drawn from.
DEFAULT_RANGES = {"families": list(FAMILIES), "resolution": [0.025, 0.1], "robot_radius": [0.1, 0.4],
                  "design_cell_radii": [0.6, 1.0], "design_cells": [40, 72], "unknown_border_p": 0.5,
                  "max_side_cells": 480}
MAX_SIDE_CELLS = DEFAULT_RANGES["max_side_cells"]


def _family_map(family: str, size: int, rng: np.random.Generator, seed: int) -> mg.GeneratedMap:
    """A map of ``family`` on a ``size``-cell design grid (one design cell ~ 0.6-1.0 robot radii)."""
    u = lambda lo, hi: int(rng.integers(lo, hi + 1))  # noqa: E731 - inclusive integer draw
    if family == "maze":
        return mg.maze(size, corridor=u(4, 7), wall=u(1, 2), seed=seed, loops=float(rng.uniform(0, 0.3)))
    if family == "rooms":
        return mg.room_grid(size, rooms=int(rng.choice([4, 6, 9, 12, 16])), wall=1, door=u(4, 6), seed=seed,
                            extra_doors=float(rng.uniform(0.1, 0.5)))
    if family == "cave":
        return mg.cave(size, fill=float(rng.uniform(0.38, 0.46)), steps=u(4, 6), seed=seed)
    if family == "office":
        return mg.office(max(size, 40), corridor=u(4, 6), room_depth=u(7, 12), wall=1, door=u(4, 5), seed=seed)
    if family == "warehouse":
        return mg.warehouse(size, rack_depth=u(1, 3), aisle=u(4, 6), rack_length=u(8, 20), cross_aisle=u(3, 6),
                            seed=seed, pillars=u(0, 10))
    if family == "hall":
        return mg.cluttered_hall(size, obstacles=u(size // 4, size // 2), max_extent=u(4, 10), seed=seed)
    raise ValueError(f"unknown genmap family {family!r}; known: {', '.join(FAMILIES)}")


def resample(data: np.ndarray, factor: float) -> np.ndarray:
    """``data`` (H, W) resampled by nearest cell to ``factor`` times as many cells per side."""
    h, w = data.shape
    rows = np.minimum((np.arange(max(int(round(h * factor)), 1)) + 0.5) / factor, h - 1).astype(np.int64)
    cols = np.minimum((np.arange(max(int(round(w * factor)), 1)) + 0.5) / factor, w - 1).astype(np.int64)
    return data[np.ix_(rows, cols)]


def generated_world(seed: int, index: int = 0, ranges: dict | None = None):
    """(GeneratedMap at the map resolution, robot radius) of a world seed; ``index`` picks the family."""
    r = {**DEFAULT_RANGES, **(ranges or {})}
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x6E4D]))
    families = list(r["families"])
    family = families[int(index) % len(families)]
    radius = float(rng.uniform(*r["robot_radius"]))
    cell = radius * float(rng.uniform(*r["design_cell_radii"]))  # metres per design cell
    size = int(rng.integers(r["design_cells"][0], r["design_cells"][1] + 1))
    border = int(rng.integers(1, 6)) if rng.random() < float(r["unknown_border_p"]) else 0
    side_m = (size + 2 * border) * cell
    lo = max(float(r["resolution"][0]), side_m / float(r["max_side_cells"]))
    res = float(np.exp(rng.uniform(np.log(lo), np.log(max(lo, float(r["resolution"][1]))))))
    design = _family_map(family, size, rng, int(rng.integers(2**31)))
    data = design.data
    if border:
        data = np.pad(data, border, constant_values=mg.UNKNOWN)
        data = _ragged_unknown(data, border, rng)
    data = resample(data, cell / res)
    params = {**design.params, "family": family, "robot_radius": radius, "design_cell_m": cell,
              "unknown_border_cells": border, "world_seed": int(seed)}
    return mg.GeneratedMap(data.astype(np.int8), res, (0.0, 0.0, 0.0), f"{family}_s{seed}", params), radius


def _ragged_unknown(data: np.ndarray, border: int, rng: np.random.Generator) -> np.ndarray:
    """SLAM-like ragged edge: a few random blobs of the outer wall ring and the free cells just
    inside it become unknown (as if never observed)."""
    out = data.copy()
    h, w = out.shape
    for _ in range(int(rng.integers(0, 4))):
        cy, cx = int(rng.integers(0, h)), int(rng.integers(0, w))
        rad = float(rng.uniform(2, 2 + 2 * border))
        yy, xx = np.ogrid[:h, :w]
        blob = (yy - cy) ** 2 + (xx - cx) ** 2 <= rad * rad
        edge = np.zeros_like(blob)
        edge[:border + 2, :] = edge[-border - 2:, :] = edge[:, :border + 2] = edge[:, -border - 2:] = True
        out[blob & edge] = mg.UNKNOWN
    return out


def _build(spec):
    gm, radius = generated_world(spec.seed, spec.index, spec.world_config)
    return gm.domain(robot_radius=radius, source=f"genmap:{gm.name}")


def _config(family: str, gap: str) -> dict:
    return dict(DEFAULT_RANGES)


register(DomainEntry(NAME, _build, world_config=_config, count_free_nodes=True,
                     summary="generated floor plans (6 families), resolutions 0.025-0.1 m, robot radii 0.1-0.4 m"))
