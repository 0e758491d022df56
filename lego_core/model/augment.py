"""Training-set augmentation by the symmetries of the unit square (the dihedral group D4).

The 2D worlds are drawn from a distribution that is invariant under the square's 8 symmetries
(reflections in x and y, and the diagonal swap): walls are horizontal or vertical with equal
probability, wall lines and gap centres are drawn symmetrically about the centre. So if node x is
a target for (start, goal, occupancy) in one world, T(x) is the target for (T(start), T(goal),
T(occupancy)) in the mirrored world, which is just as likely. Applying all 8 maps to every training
row gives the CVAE 8x the worlds at no extraction cost (measured in models/README.md).

Caveat: the symmetry holds for the world distribution, not for each extraction: targets are
extracted against the fixed Halton graphs (seed 0), which are not symmetric, so a mirrored target
is the target of the mirrored Halton graph, not exactly of ours. The CVAE learns a distribution
over such nodes, so this is noise of the order of the Halton spacing, not a bias.

Only for domains whose normalized bounds are the unit square *and* whose world distribution is
symmetric: the generated 2D worlds, not a map (a model of one building learns that building; its
mirror image is another building). The condition layout is ``Domain.condition``'s: normalized start
(2), normalized goal (2), n x n occupancy with row 0 at the lowest y and column 0 at the lowest x.
"""
from __future__ import annotations

import itertools

import numpy as np

AUGMENTATIONS = ("none", "d4")

#: (swap, flip_x, flip_y): swap the axes first, then mirror; the identity first.
D4 = tuple(itertools.product((False, True), repeat=3))


def transform_points(p: np.ndarray, swap: bool, flip_x: bool, flip_y: bool) -> np.ndarray:
    """Points in [0, 1]^2 (rows) under one symmetry of the square."""
    q = np.array(p, dtype=np.float32, copy=True).reshape(-1, 2)
    if swap:
        q = q[:, ::-1].copy()
    if flip_x:
        q[:, 0] = 1.0 - q[:, 0]
    if flip_y:
        q[:, 1] = 1.0 - q[:, 1]
    return q


def transform_grids(g: np.ndarray, swap: bool, flip_x: bool, flip_y: bool) -> np.ndarray:
    """Occupancy grids (m, n, n) [row = y, column = x] under the same symmetry."""
    if swap:
        g = g.transpose(0, 2, 1)
    if flip_x:
        g = g[:, :, ::-1]
    if flip_y:
        g = g[:, ::-1, :]
    return np.ascontiguousarray(g)


def transform_conditions(y: np.ndarray, swap: bool, flip_x: bool, flip_y: bool) -> np.ndarray:
    y = np.asarray(y, dtype=np.float32)
    n = int(round((y.shape[1] - 4) ** 0.5))
    if y.shape[1] != 4 + n * n:
        raise ValueError(f"a 2D condition is start(2) + goal(2) + n*n occupancy; got length {y.shape[1]}")
    out = np.empty_like(y)
    out[:, 0:2] = transform_points(y[:, 0:2], swap, flip_x, flip_y)
    out[:, 2:4] = transform_points(y[:, 2:4], swap, flip_x, flip_y)
    out[:, 4:] = transform_grids(y[:, 4:].reshape(-1, n, n), swap, flip_x, flip_y).reshape(len(y), -1)
    return out


def augment_d4(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(8N, 2) targets and (8N, c) conditions: every row under each of the 8 symmetries (identity first)."""
    X = np.asarray(X, dtype=np.float32)
    if X.ndim != 2 or X.shape[1] != 2:
        raise ValueError(f"d4 augmentation is for 2D targets; got shape {X.shape}")
    xs = [transform_points(X, *t) for t in D4]
    ys = [transform_conditions(y, *t) for t in D4]
    return np.concatenate(xs), np.concatenate(ys)


def augment(X: np.ndarray, y: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if kind == "none":
        return np.asarray(X, np.float32), np.asarray(y, np.float32)
    if kind == "d4":
        return augment_d4(X, y)
    raise ValueError(f"unknown augmentation {kind!r}; choose from {AUGMENTATIONS}")
