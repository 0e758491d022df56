"""greedy_thin: the vectorized rounds give exactly the sequential greedy answer; thin_to keeps n."""
from __future__ import annotations

import numpy as np
import pytest
from lego_core.samplers.thinning import greedy_thin, thin_to


def greedy_thin_reference(states, min_spacing):
    """The sequential rule as a plain loop."""
    kept = []
    for i, s in enumerate(np.asarray(states, dtype=float)):
        if all(np.linalg.norm(s - states[j]) >= min_spacing for j in kept):
            kept.append(i)
    return np.asarray(kept, dtype=np.int64)


@pytest.mark.parametrize("seed", range(150))
def test_rounds_equal_the_sequential_rule(seed):
    rng = np.random.default_rng(seed)
    m, spacing, clustered = int(rng.integers(0, 121)), float(rng.uniform(0.0, 0.3)), bool(seed % 2)
    pts = rng.random((m, 2))
    if clustered and m:  # most of the mass at a few points, like a CVAE at a gap
        centres = rng.random((3, 2))
        pts = centres[rng.integers(0, 3, m)] + rng.normal(0, 0.01, (m, 2))
    keep = greedy_thin(pts, spacing)
    assert np.array_equal(keep, greedy_thin_reference(pts, spacing))
    # Definition of the rule: kept states are pairwise >= spacing apart; every dropped state is
    # closer than spacing to a kept state drawn before it
    if len(keep) > 1:
        d = np.linalg.norm(pts[keep][:, None] - pts[keep][None], axis=-1)
        assert d[~np.eye(len(keep), dtype=bool)].min() >= spacing
    kept = set(keep.tolist())
    for i in range(m):
        if i not in kept:
            assert any(j < i and np.linalg.norm(pts[i] - pts[j]) < spacing for j in kept)


@pytest.mark.parametrize("seed", range(40))
def test_spread_is_the_rule_on_the_first_state_per_cell(seed):
    from lego_core.samplers.thinning import first_per_cell, spread_indices

    rng = np.random.default_rng(seed)
    centres = rng.random((4, 2))
    pts = centres[rng.integers(0, 4, 300)] + rng.normal(0, 0.02, (300, 2))
    s = 0.03
    first = first_per_cell(pts, s / np.sqrt(2))
    expect = first[greedy_thin_reference(pts[first], s)][:100]
    got = spread_indices(pts, 100, s)
    k = len(expect)
    assert np.array_equal(got[:k], expect)
    assert len(got) == 100 and len(set(got.tolist())) == 100
    assert np.all(np.diff(got[k:]) > 0)  # the fill: dropped states, in draw order
    d = np.linalg.norm(pts[got[:k]][:, None] - pts[got[:k]][None], axis=-1)
    assert k < 2 or d[~np.eye(k, dtype=bool)].min() >= s


def test_thin_to_fills_with_dropped_states_in_draw_order():
    pts = np.array([[0.0, 0.0], [0.001, 0.0], [0.5, 0.5], [0.002, 0.0], [0.9, 0.9]])
    out = thin_to(pts, 4, 0.1)
    assert np.array_equal(out, pts[[0, 2, 4, 1]])
    assert np.array_equal(thin_to(pts, 2, 0.1), pts[[0, 2]])
    assert np.array_equal(thin_to(pts, 5, 0.0), pts)


def test_first_n_only():
    pts = np.random.default_rng(0).random((200, 2))
    assert np.array_equal(greedy_thin(pts, 0.05, 10), greedy_thin(pts, 0.05)[:10])


def test_higher_dimensions():
    pts = np.random.default_rng(1).random((150, 5))
    assert np.array_equal(greedy_thin(pts, 0.3), greedy_thin_reference(pts, 0.3))


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_learned_sampler_rejects_bad_spacing(bad):
    from lego_core.samplers.learned import LearnedSampler

    with pytest.raises(ValueError, match="min_spacing"):
        LearnedSampler.__init__(object.__new__(LearnedSampler), model=_FakeLoaded(), min_spacing=bad)


class _FakeLoaded:
    dataset = {"scheme": "lego"}
