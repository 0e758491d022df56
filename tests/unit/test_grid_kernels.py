"""The compiled cold-query kernels equal their numpy references: the segment traversal answers as
``BlockedGrid._traverse`` on random and degenerate segments, and the A* finds paths of the grid
optimum's length (``grid_shortest_path``) made of its allowed moves."""
import numpy as np
import pytest

from lego_core.domains.occupancy import OccupancyGridDomain
from lego_core.geometry.grid import BlockedGrid
from lego_core.geometry import grid_kernels
from lego_core.search import grid_astar
from lego_core.search.grid_search import grid_shortest_path


def test_numba_is_installed_and_the_kernels_are_used():
    # pinned in requirements.lock; the numpy paths are only the fallback
    assert grid_kernels.AVAILABLE and grid_astar.AVAILABLE


def _degenerate_segments(rng, h, w, m):
    a = rng.random((m, 2)) * (w + 2, h + 2) - 1.0  # some off the grid
    b = a + rng.normal(0, 6.0, (m, 2))
    k = m // 8
    b[:k, 0] = a[:k, 0]  # vertical
    b[k:2 * k, 1] = a[k:2 * k, 1]  # horizontal
    b[2 * k:3 * k] = a[2 * k:3 * k]  # points
    a[3 * k:4 * k, 0] = b[3 * k:4 * k, 0] = rng.integers(0, w, k)  # along a cell boundary
    a[4 * k:5 * k] = np.floor(a[4 * k:5 * k])  # from a cell corner
    b[4 * k:5 * k] = a[4 * k:5 * k] + rng.integers(-5, 6, (k, 2))  # to another corner: through corners
    b[5 * k:6 * k, 0] = a[5 * k:6 * k, 0] + 1e-310  # subnormal motion
    return a, b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_segment_kernel_equals_the_numpy_traversal(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(5, 60, size=2)
    grid = BlockedGrid(rng.random((h, w)) < 0.15, resolution=1.0)
    a, b = _degenerate_segments(rng, h, w, 4000)
    want = grid._traverse_chunked(a, b)
    got = grid_kernels.segments_blocked(grid.blocked, a, b)
    assert 0.2 < want.mean() < 0.95
    assert np.array_equal(got, want)


@pytest.mark.parametrize("seed", range(6))
def test_astar_is_optimal_and_uses_allowed_moves(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(8, 50, size=2)
    data = np.where(rng.random((h, w)) < 0.3, 100, 0).astype(np.int8)
    d = OccupancyGridDomain(data, 1.0)
    free = np.argwhere(~d.grid.blocked)
    for _ in range(10):
        s, g = free[rng.integers(len(free), size=2)]
        cells = grid_astar.astar8(d.grid.blocked, s, g)
        ref = grid_shortest_path(d, d.grid.cell_centers(*s), d.grid.cell_centers(*g))
        if not ref.success:
            assert cells is None
            continue
        assert np.array_equal(cells[0], s) and np.array_equal(cells[-1], g)
        steps = np.diff(cells, axis=0)
        assert (np.abs(steps).max(axis=1) == 1).all() and not d.grid.blocked[cells[:, 0], cells[:, 1]].any()
        diag = np.flatnonzero(np.abs(steps).sum(axis=1) == 2)
        assert not d.grid.blocked[cells[diag, 0], cells[diag + 1, 1]].any()  # both side cells free
        assert not d.grid.blocked[cells[diag + 1, 0], cells[diag, 1]].any()
        assert np.hypot(*steps.T).sum() == pytest.approx(ref.cost, abs=1e-9)


def test_small_batches_take_the_kernel_and_answer_as_the_numpy_traversal():
    rng = np.random.default_rng(9)
    grid = BlockedGrid(rng.random((30, 40)) < 0.1, resolution=0.5, origin=(1.0, -2.0))
    lo, hi = grid.lower, grid.upper
    a = lo + rng.random((200, 2)) * (hi - lo)
    b = a + rng.normal(0, 3.0, a.shape)
    b[:5] = [1e300, -1e300]  # far off the grid: blocked, no huge loop
    b[5] = np.nan
    got = grid.segments_blocked(a, b)  # <= _KERNEL_BATCH: the kernel alone
    ua, ub = (a - grid.origin) / grid.resolution, (b - grid.origin) / grid.resolution
    want = grid._traverse_chunked(ua[6:], ub[6:])
    assert got[:6].all() and np.array_equal(got[6:], want)


def test_strict_corners_block_a_segment_through_a_blocked_cells_corner_in_both_traversals():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 0] = True  # x in [0, 1), y in [0, 1)
    grid = BlockedGrid(blocked, 1.0)
    a, b = np.array([[0.5, 1.5]]), np.array([[1.5, 0.5]])  # through the corner (1, 1) of that cell
    assert not grid._traverse_chunked(a, b)[0] and not grid_kernels.segments_blocked(blocked, a, b)[0]
    assert grid._traverse_chunked(a, b, strict_corners=True)[0]
    assert grid_kernels.segments_blocked(blocked, a, b, strict_corners=True)[0]
    assert grid.segments_blocked(a, b, strict_corners=True)[0] and not grid.segments_blocked(a, b)[0]
    far = np.array([[2.5, 2.5]]), np.array([[1.5, 1.5]])  # through corner (2, 2): its cells are free
    assert not grid.segments_blocked(*far, strict_corners=True)[0]


@pytest.mark.parametrize("seed", [3, 4])
def test_strict_corner_traversals_agree_and_are_never_looser(seed):
    rng = np.random.default_rng(seed)
    h, w = rng.integers(5, 40, size=2)
    grid = BlockedGrid(rng.random((h, w)) < 0.15, resolution=1.0)
    a, b = _degenerate_segments(rng, h, w, 3000)
    c = np.floor(a[:500]) + 0.5  # centre to centre: many pass exactly through corners
    d = c + rng.integers(-6, 7, (500, 2))
    a, b = np.vstack([a, c]), np.vstack([b, d])
    strict = grid._traverse_chunked(a, b, strict_corners=True)
    assert np.array_equal(grid_kernels.segments_blocked(grid.blocked, a, b, strict_corners=True), strict)
    default = grid._traverse_chunked(a, b)
    assert (strict >= default).all() and (strict > default).any()
