"""Halton points in a domain's bounds (scipy.stats.qmc.Halton, scrambled, seeded).

The sparse graph of LEGO is "the first N nodes of the same sequence" as the dense graph, so
``halton_points(n, ...)[:m] == halton_points(m, ...)`` for the same seed: a prefix property the
tests check.

The unit-cube sequence of each (dimension, seed) is cached (LRU, at most ``_MAX_SEQUENCES``
sequences of up to ``_MAX_CACHED_POINTS`` points each) and extended on demand, so a query that
needs points 0..n-1 (or skip..skip+n-1) again only scales a slice. Constructing ``qmc.Halton`` costs
1-2 ms (its scrambling permutations), which every planning query used to pay twice; a cached call
costs ~10 us. The values are bit-identical to a fresh engine's: scipy generates point k from k
alone, so chunked generation equals one call (tests/unit/test_graphs.py checks both).
"""
from __future__ import annotations

import threading
from collections import OrderedDict

import numpy as np
from scipy.stats import qmc

_MAX_SEQUENCES = 32
_MAX_CACHED_POINTS = 1 << 16  # per sequence; longer requests are generated directly
_MIN_GROWTH = 1024


class _Sequence:
    __slots__ = ("engine", "points")

    def __init__(self, dim: int, seed):
        self.engine = qmc.Halton(d=dim, scramble=True, seed=np.random.default_rng(seed))
        self.points = np.zeros((0, dim))


_cache: "OrderedDict[tuple, _Sequence]" = OrderedDict()
_lock = threading.Lock()


def _engine(dim: int, seed, skip: int):
    engine = qmc.Halton(d=dim, scramble=True, seed=np.random.default_rng(seed))
    if skip:
        engine.fast_forward(skip)
    return engine


def _unit_points(dim: int, seed, skip: int, n: int) -> np.ndarray:
    """Points skip .. skip+n-1 of the unit-cube sequence (a view into the cache: do not write)."""
    end = skip + n
    try:
        key = (dim, int(seed))
    except TypeError:  # a seed that is not an integer (SeedSequence, Generator): no caching
        key = None
    if key is None or end > _MAX_CACHED_POINTS:
        return _engine(dim, seed, skip).random(n)
    with _lock:
        seq = _cache.get(key)
        if seq is None:
            seq = _cache[key] = _Sequence(dim, seed)
            while len(_cache) > _MAX_SEQUENCES:
                _cache.popitem(last=False)
        else:
            _cache.move_to_end(key)
        have = len(seq.points)
        if end > have:
            # a new sequence gets exactly what is asked (a sampler's one-off seed costs what it did);
            # one asked for more grows geometrically
            grow = (end if not have else min(max(end, 2 * have, _MIN_GROWTH), _MAX_CACHED_POINTS)) - have
            more = seq.engine.random(grow)
            seq.points = np.concatenate([seq.points, more]) if have else more
        return seq.points[skip:end]


def halton_points(n: int, lower: np.ndarray, upper: np.ndarray, seed: int = 0, skip: int = 0) -> np.ndarray:
    """Points ``skip .. skip+n-1`` of the seeded, scrambled Halton sequence, scaled to the bounds."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if n < 0 or skip < 0:
        raise ValueError(f"n and skip must be >= 0, got n={n}, skip={skip}")
    if lower.ndim != 1 or lower.shape != upper.shape:
        raise ValueError(f"lower and upper must be 1-D of the same length, got {lower.shape} and {upper.shape}")
    if n == 0:
        return np.zeros((0, len(lower)))
    if np.any(lower >= upper):  # what qmc.scale checks
        raise ValueError("Bounds are not consistent 'l_bounds' < 'u_bounds'")
    # the same arithmetic as qmc.scale (sample * (upper - lower) + lower): identical values
    return _unit_points(len(lower), seed, int(skip), int(n)) * (upper - lower) + lower
