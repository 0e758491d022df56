"""The capped r-disc join of new roadmap vertices: each new vertex's k nearest old vertices and its k
nearest other new vertices within a radius (``Roadmap.add_vertices``' ``max_neighbours``).

``capped_pairs(old, new, r, k)`` -> (i, j) index pairs, i < j (old vertices 0..n_old-1, new ones
n_old..), each edge once: new-old pairs by new vertex (nearest first), then new-new pairs (an edge
when either end chose the other). Distances are Euclidean, a pair within ``r`` inclusive (as the r-disc rule's
``sparse_distance_matrix``), ties between equally near neighbours to the lower index.

A compiled (numba) search over the points sorted by their first coordinate (from a new point's
first coordinate outward, until the gap in it alone exceeds the radius or the k-th distance so
far), which is why this is our own code: scipy's
``cKDTree.query(k=..., distance_upper_bound=r)`` for the new points against the old and the new
took 0.9 ms for depot's 300 learned nodes at N = 1000 (~1.4 us a query point on the session-7
machine) against ~0.1 ms here (docs/measurements.md, "Session 7: learned map query at Halton's
cost"). Without numba, ``available()`` is False and the caller uses its KD-trees.
"""
from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - depends on the installation
    numba = None


def available() -> bool:
    return numba is not None


def _njit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if numba is not None else fn


@_njit
def _nearest_in_strip(pts, xs, order, q, r2, r, k, skip, best_d, best_j):  # pragma: no cover - compiled
    """The k nearest of ``pts`` (sorted by x: ``xs``, ``order``) to point ``q`` within sqrt(r2),
    excluding index ``skip``, into best_d / best_j (ascending distance, ties to the lower index);
    returns how many. Walks outward from q's x in both directions, nearer x first, and stops a side
    once its x gap alone exceeds the radius or the k-th best distance."""
    n = xs.shape[0]
    right = np.searchsorted(xs, q[0])
    left = right - 1
    got = 0
    dim = pts.shape[1]
    while left >= 0 or right < n:
        gl = q[0] - xs[left] if left >= 0 else np.inf
        gr = xs[right] - q[0] if right < n else np.inf
        if gl <= gr:
            t, gap = left, gl
            left -= 1
        else:
            t, gap = right, gr
            right += 1
        limit = r2 if got < k else min(r2, best_d[k - 1])
        if gap * gap > limit:
            break  # every point left on either side is at least this gap away in x
        j = order[t]
        if j == skip:
            continue
        d2 = 0.0
        for c in range(dim):
            diff = pts[j, c] - q[c]
            d2 += diff * diff
        if d2 > r2:
            continue
        if got == k and (d2 > best_d[k - 1] or (d2 == best_d[k - 1] and j > best_j[k - 1])):
            continue
        p = got if got < k else k - 1  # insert, keeping ascending (distance, index)
        while p > 0 and (best_d[p - 1] > d2 or (best_d[p - 1] == d2 and best_j[p - 1] > j)):
            best_d[p] = best_d[p - 1]
            best_j[p] = best_j[p - 1]
            p -= 1
        best_d[p] = d2
        best_j[p] = j
        if got < k:
            got += 1
    return got


@_njit
def _capped_pairs(old, new, r, k):  # pragma: no cover - compiled
    n_old, m = old.shape[0], new.shape[0]
    r2 = r * r
    best_d = np.empty(k)
    old_order = np.argsort(old[:, 0])
    old_xs = old[old_order, 0].copy()
    new_order = np.argsort(new[:, 0])
    new_xs = new[new_order, 0].copy()
    chosen = np.full((m, k), -1, dtype=np.int64)  # each new point's nearest new points
    out = np.empty((m * 2 * k, 2), dtype=np.int64)
    c = 0
    for i in range(m):
        if n_old:
            got = _nearest_in_strip(old, old_xs, old_order, new[i], r2, r, k, -1, best_d, chosen[i])
            for t in range(got):
                out[c, 0] = chosen[i, t]
                out[c, 1] = n_old + i
                c += 1
    for i in range(m):
        chosen[i, :] = -1
        _nearest_in_strip(new, new_xs, new_order, new[i], r2, r, k, i, best_d, chosen[i])
    for i in range(m):  # pair (i, j): once, from its lower end unless only the upper one chose it
        for t in range(k):
            j = chosen[i, t]
            if j < 0:
                break
            if j < i:
                mutual = False
                for u in range(k):
                    if chosen[j, u] == i:
                        mutual = True
                        break
                if mutual:
                    continue
            out[c, 0] = n_old + min(i, j)
            out[c, 1] = n_old + max(i, j)
            c += 1
    return out[:c].copy()


def capped_pairs(old: np.ndarray, new: np.ndarray, r: float, k: int) -> np.ndarray:
    """(p, 2) int64 pairs (module docstring) for old (n_old, d) and new (m, d) points."""
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    new = np.ascontiguousarray(new, dtype=np.float64)
    if new.ndim != 2 or len(new) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    old = np.ascontiguousarray(old, dtype=np.float64).reshape(-1, new.shape[1])
    return _capped_pairs(old, new, float(r), int(k))


def _warm() -> None:
    """Compile, or load from numba's cache, the kernel now (at import), not in a query."""
    for old_writeable in (True, False):  # a kept Halton roadmap's vertices are read-only: another numba type
        for new_writeable in (True, False):
            old, new = np.zeros((2, 2)), np.ones((2, 2))
            old.setflags(write=old_writeable)
            new.setflags(write=new_writeable)
            capped_pairs(old, new, 2.0, 1)


if numba is not None:
    _warm()
