"""OMPL planners as peers (PyPI's ``ompl`` 2.0.1): PRM, PRMstar, RRTConnect on the same worlds, with
our validity checker plugged in as a StateValidityChecker and our exact edge test as a
MotionValidator, each with the same time budget (``checker="grid"``, for occupancy maps: a grid
look-up per state and OMPL's discrete motion checks instead, see ``grid_validity``).

Time to first solution: ``solve(budget)`` returns at the first exact solution for PRM and
RRTConnect; PRMstar, an optimizing planner, is given a PathLengthOptimizationObjective whose cost
threshold is +inf so it, too, stops at its first solution. (Known quirk: PRM's first-solution time
from one solve() call is noisy because its solution check waits on a lock; every row is measured
the same way.) OMPL runs in worker processes whose stderr is discarded: the nanobind bindings print
reference-leak warnings at interpreter exit.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np

PEERS = ("ompl-prm", "ompl-prmstar", "ompl-rrtconnect")


def _silence():
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)


#: ``solve_with_ompl`` checkers: "domain" (the domain's is_valid per state and its exact edge test
#: as the MotionValidator) or "grid" (occupancy maps: one look-up in the inflated grid per state,
#: OMPL's own discrete motion validator; see ``grid_validity``).
CHECKERS = ("domain", "grid")
#: "grid": OMPL checks states along a motion every this many grid cells.
GRID_MOTION_RESOLUTION_CELLS = 0.5


def grid_validity(domain):
    """A state validity function for OMPL that is a single look-up in an occupancy domain's inflated
    grid (cells outside the map are blocked): plain Python on a bytes copy of the grid, no numpy per
    state, so OMPL's per-state callback costs what a C++ checker's Python call costs."""
    grid = domain.grid
    h, w = grid.shape
    cells = grid.blocked.tobytes()
    x0, y0 = grid.origin
    inv = 1.0 / grid.resolution
    floor = math.floor

    def valid(s) -> bool:
        c, r = floor((s[0] - x0) * inv), floor((s[1] - y0) * inv)
        return 0 <= r < h and 0 <= c < w and not cells[r * w + c]

    return valid


def solve_with_ompl(planner_name: str, domain, start, goal, budget_s: float, seed: int,
                    checker: str = "domain") -> dict:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    dim = domain.dim
    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    for i in range(dim):
        bounds.setLow(i, float(domain.lower[i]))
        bounds.setHigh(i, float(domain.upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    if checker not in CHECKERS:
        raise ValueError(f"checker must be one of {CHECKERS}, got {checker!r}")
    if checker == "grid":
        if not hasattr(domain, "grid") or dim != 2:
            raise ValueError("checker 'grid' needs an occupancy-grid domain")
        si.setStateValidityChecker(grid_validity(domain))
        # OMPL's discrete motion validator: states every GRID_MOTION_RESOLUTION_CELLS cells
        si.setStateValidityCheckingResolution(
            GRID_MOTION_RESOLUTION_CELLS * domain.grid.resolution / space.getMaximumExtent())
    else:
        def valid(s):
            return bool(domain.is_valid(np.array([[s[i] for i in range(dim)]]))[0])

        class Motion(ob.MotionValidator):
            def checkMotion(self, s1, s2, *args):
                a = np.array([[s1[i] for i in range(dim)]])
                b = np.array([[s2[i] for i in range(dim)]])
                return bool(domain.edges_valid(a, b)[0])

        si.setStateValidityChecker(valid)
        motion = Motion(si)
        si.setMotionValidator(motion)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s, g = space.allocState(), space.allocState()
    for i in range(dim):
        s[i], g[i] = float(start[i]), float(goal[i])
    pdef.setStartAndGoalStates(s, g)
    cls = {"ompl-prm": og.PRM, "ompl-prmstar": og.PRMstar, "ompl-rrtconnect": og.RRTConnect}[planner_name]
    if planner_name == "ompl-prmstar":
        obj = ob.PathLengthOptimizationObjective(si)
        obj.setCostThreshold(ob.Cost(math.inf))
        pdef.setOptimizationObjective(obj)
    planner = cls(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    t0 = time.perf_counter()
    status = planner.solve(float(budget_s))
    elapsed = time.perf_counter() - t0
    exact = bool(pdef.hasExactSolution()) if hasattr(pdef, "hasExactSolution") else "Exact" in str(status)
    if not exact:
        return {"success": False, "time_s": elapsed, "cost": None, "path": None}
    path = pdef.getSolutionPath()
    states = np.array([[path.getState(k)[i] for i in range(dim)] for k in range(path.getStateCount())])
    ok = bool(domain.edges_valid(states[:-1], states[1:]).all())
    cost = float(np.linalg.norm(np.diff(states, axis=0), axis=1).sum())
    return {"success": ok, "time_s": elapsed, "cost": cost if ok else None, "path": states.tolist() if ok else None}


def _job(args):
    planner_name, world_spec, start, goal, budget_s, seed = args
    domain = world_spec.build()
    return solve_with_ompl(planner_name, domain, np.asarray(start), np.asarray(goal), budget_s, seed)


def run_peer(planner_name: str, jobs: list[tuple], workers: int = 1, progress: bool = True) -> list[dict]:
    """Solve each (world_spec, start, goal, budget, seed) in worker processes; results in order."""
    from concurrent.futures import ProcessPoolExecutor

    try:
        import ompl  # noqa: F401
    except ImportError as exc:
        raise RuntimeError(f"OMPL is not installed ({exc}); run scripts/setup.sh") from None
    args = [(planner_name, *job) for job in jobs]
    out = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(args), desc=planner_name, unit="problem", leave=False, dynamic_ncols=True)
    with ProcessPoolExecutor(max_workers=workers, initializer=_silence) as pool:
        for res in pool.map(_job, args):
            out.append(res)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return out
