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

State space: the domain's ``state_space_components()`` (``domains.periodic.SpaceComponent``). A
Euclidean domain (2D worlds, maps) is one RealVectorStateSpace with the domain's bounds; a chain is
a CompoundStateSpace, an SO2StateSpace per periodic joint and a RealVectorStateSpace per run of
bounded coordinates (the snake's base x, y; its limited joints), each weighted 1. OMPL's compound
distance sums its factors' distances (an L1 over the joints where our roadmaps use the L2 norm of
the wrapped difference): it steers OMPL's nearest neighbours and RRTConnect's range only. Validity is
ours on both sides: states by ``Domain.is_valid``, motions by ``Domain.edges_valid`` (the chains:
interpolation the short way round, checked so that no chain point moves more than the domain's
``workspace_step`` between checked states, the same edge test our roadmaps use); path cost is
``Domain.edge_cost`` (the wrapped length on a torus).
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


class _OmplSpace:
    """An OMPL state space for ``domain`` and the conversions between its states and our rows."""

    def __init__(self, ob, domain):
        self.dim = domain.dim
        comps = domain.state_space_components()
        covered = sorted(i for c in comps for i in c.indices)
        if covered != list(range(self.dim)):
            raise ValueError(f"{domain.name}: state space components cover coordinates {covered}, not 0..{self.dim - 1}")
        if len(comps) == 1 and comps[0].kind == "real":  # Euclidean: a plain vector space
            self.space, self.comps = self._real(ob, domain, comps[0].indices), None
            return
        self.comps = comps
        self.space = ob.CompoundStateSpace()
        for c in comps:
            if c.kind == "so2":
                self.space.addSubspace(ob.SO2StateSpace(), 1.0)
            elif c.kind == "real":
                self.space.addSubspace(self._real(ob, domain, c.indices), 1.0)
            else:
                raise ValueError(f"{domain.name}: no OMPL state space for a {c.kind!r} component")

    @staticmethod
    def _real(ob, domain, indices):
        space = ob.RealVectorStateSpace(len(indices))
        bounds = ob.RealVectorBounds(len(indices))
        for k, i in enumerate(indices):
            bounds.setLow(k, float(domain.lower[i]))
            bounds.setHigh(k, float(domain.upper[i]))
        space.setBounds(bounds)
        return space

    def to_row(self, s) -> np.ndarray:
        if self.comps is None:
            return np.array([s[i] for i in range(self.dim)], dtype=float)
        row = np.empty(self.dim)
        for k, c in enumerate(self.comps):
            sub = s[k]
            if c.kind == "so2":
                row[c.indices[0]] = sub.value
            else:
                row[list(c.indices)] = [sub[j] for j in range(len(c.indices))]
        return row

    def set_state(self, s, values) -> None:
        if self.comps is None:
            for i in range(self.dim):
                s[i] = float(values[i])
            return
        for k, c in enumerate(self.comps):
            if c.kind == "so2":
                s[k].value = float(values[c.indices[0]])
            else:
                for j, i in enumerate(c.indices):
                    s[k][j] = float(values[i])


def solve_with_ompl(planner_name: str, domain, start, goal, budget_s: float, seed: int,
                    checker: str = "domain") -> dict:
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    ospace = _OmplSpace(ob, domain)
    space = ospace.space
    si = ob.SpaceInformation(space)
    if checker not in CHECKERS:
        raise ValueError(f"checker must be one of {CHECKERS}, got {checker!r}")
    if checker == "grid":
        if not hasattr(domain, "grid") or domain.dim != 2:
            raise ValueError("checker 'grid' needs an occupancy-grid domain")
        si.setStateValidityChecker(grid_validity(domain))
        # OMPL's discrete motion validator: states every GRID_MOTION_RESOLUTION_CELLS cells
        si.setStateValidityCheckingResolution(
            GRID_MOTION_RESOLUTION_CELLS * domain.grid.resolution / space.getMaximumExtent())
    else:
        def valid(s):
            return bool(domain.is_valid(ospace.to_row(s)[None])[0])

        class Motion(ob.MotionValidator):
            def checkMotion(self, s1, s2, *args):
                return bool(domain.edges_valid(ospace.to_row(s1)[None], ospace.to_row(s2)[None])[0])

        si.setStateValidityChecker(valid)
        motion = Motion(si)
        si.setMotionValidator(motion)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s, g = space.allocState(), space.allocState()
    ospace.set_state(s, start)
    ospace.set_state(g, goal)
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
    states = np.array([ospace.to_row(path.getState(k)) for k in range(path.getStateCount())])
    ok = bool(domain.edges_valid(states[:-1], states[1:]).all())
    cost = float(domain.edge_cost(states[:-1], states[1:]).sum())
    return {"success": ok, "time_s": elapsed, "cost": cost if ok else None, "path": states.tolist() if ok else None}


def _job(args):
    planner_name, checker, world_spec, start, goal, budget_s, seed = args
    domain = world_spec.build()
    return solve_with_ompl(planner_name, domain, np.asarray(start), np.asarray(goal), budget_s, seed, checker=checker)


def run_peer(planner_name: str, jobs: list[tuple], workers: int = 1, progress: bool = True,
             checker: str = "domain") -> list[dict]:
    """Solve each (world_spec, start, goal, budget, seed) in worker processes; results in order.
    ``checker``: see ``CHECKERS`` ("grid" for occupancy maps)."""
    if checker not in CHECKERS:
        raise ValueError(f"checker must be one of {CHECKERS}, got {checker!r}")
    from concurrent.futures import ProcessPoolExecutor

    try:
        import ompl  # noqa: F401
    except ImportError as exc:
        raise RuntimeError(f"OMPL is not installed ({exc}); run scripts/setup.sh") from None
    args = [(planner_name, checker, *job) for job in jobs]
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
