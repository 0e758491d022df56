"""The map-agnostic learned sampler: nodes drawn from the map model's density over blocks.

Per map (once, cached per domain object like ``graphs.world``'s per-world state): the map's raster
at the robot's scale, the network's per-block coefficients (one convolution) and the blocks grouped
into regions (``region_draw.BlockRegions``). Per query: ``n`` blocks drawn from the model's density
by rejection from per-region bounds (``region_draw.draw_blocks``: O(regions + draws), exact in
distribution; without numba, the old way: every block's logit, a softmax and an inverse CDF), and
one uniform point in a free map cell of each (``MapRaster.draw_in_blocks``): every node is valid,
nothing is rejected, no torch call.

``min_spacing`` > 0 spreads the nodes as the CVAE sampler does: ``candidates * n`` draws thinned
in draw order (``thinning.thin_to``), topped up unthinned if too few remain.

The model is used only on maps inside its recorded range (``model.map_checkpoint``);
``load_map_sampler`` raises ``CheckpointError`` with the reason otherwise, which the sampler
registry turns into the Halton fallback with that reason.
"""
from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass

import numpy as np

from lego_core.model.checkpoint import CheckpointError
from lego_core.model.map_raster import MapRaster, fold_coefficients, query_logits, rasterize, scaled_centres
from lego_core.problem import Problem
from lego_core.samplers import region_draw
from lego_core.samplers.base import Sampler
from lego_core.samplers.thinning import thin_to


@dataclass(frozen=True, eq=False)
class MapFeatures:
    """What the sampler keeps per map: the raster, the candidate blocks' centres and coefficients."""

    raster: MapRaster
    centres: np.ndarray  # float32 (n_c, 2): candidate block centres in robot radii
    coef: np.ndarray  # float32 (len(QUERY_FEATURES), n_c)
    #: what a query reads: the centres as two contiguous rows, the coefficients folded (map_raster.query_logits)
    centre_rows: np.ndarray = None  # float32 (2, n_c)
    folded: np.ndarray = None  # float32 (5, n_c)
    #: the candidates grouped into regions for the per-query draw (region_draw)
    regions: region_draw.BlockRegions = None

    def __post_init__(self):
        if self.centre_rows is None:
            object.__setattr__(self, "centre_rows", np.ascontiguousarray(self.centres.T))
        if self.folded is None:
            object.__setattr__(self, "folded", fold_coefficients(self.coef))
        if self.regions is None:
            object.__setattr__(self, "regions", region_draw.BlockRegions(
                self.centre_rows, self.folded, self.raster.candidates, self.raster.shape))

    def weights(self, start, goal) -> np.ndarray:
        """float32 unnormalized probabilities of the candidate blocks for a query (max 1)."""
        w = query_logits(self.centre_rows, self.folded, self.raster.robot_radius, start, goal)
        w -= w.max()
        return np.exp(w, out=w)

    def cdf(self, start, goal) -> np.ndarray:
        """float64 unnormalized CDF of the candidate blocks for a query (every block evaluated)."""
        return np.cumsum(self.weights(start, goal), dtype=np.float64)

    def draw(self, start, goal, k: int, rng: np.random.Generator) -> np.ndarray:
        """``k`` i.i.d. candidate indices from the query's density: by rejection from the regions'
        bounds where numba is installed (region_draw), else by inverse CDF over every block."""
        if region_draw.available():
            return region_draw.draw_blocks(self.regions, self.centre_rows, self.folded, self.raster.robot_radius,
                                           start, goal, k, rng, lambda: self.cdf(start, goal))
        cdf = self.cdf(start, goal)
        return np.minimum(np.searchsorted(cdf, rng.random(k) * cdf[-1], side="right"), len(cdf) - 1)


class MapLearnedSampler(Sampler):
    uses_problem = True
    learned = True

    def __init__(self, model, name: str = "lego", min_spacing: float = 0.0, candidates: float = 3.0):
        if not (np.isfinite(min_spacing) and min_spacing >= 0):
            raise ValueError(f"min_spacing must be a finite number >= 0, got {min_spacing}")
        if not (np.isfinite(candidates) and candidates >= 1):
            raise ValueError(f"candidates must be a finite number >= 1, got {candidates}")
        self.model = model
        self.name = name
        self.min_spacing = float(min_spacing)
        self.candidates = float(candidates)
        self.last_note = ""
        self._features: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._lock = threading.Lock()

    def features(self, domain) -> MapFeatures:
        """The per-map part (computed on the first query of a map, then reused)."""
        with self._lock:
            hit = self._features.get(domain)
        if hit is not None:
            return hit
        feats = compute_features(self.model, domain)
        with self._lock:
            self._features[domain] = feats
        return feats

    def warm_up(self, domain) -> None:
        """``Planner.warm_up``'s hook: the per-map part now (the node: at map ingest), not in the first query."""
        if getattr(domain, "name", "") == "occupancy":
            self.features(domain)

    def density(self, problem: Problem) -> tuple[MapFeatures, np.ndarray]:
        """(the map's features, the query's probability of each candidate block)."""
        f = self.features(problem.domain)
        w = f.weights(problem.start, problem.goal)
        return f, w / w.sum(dtype=np.float64)

    def _sample(self, problem: Problem, n: int, rng: np.random.Generator):
        f = self.features(problem.domain)
        if len(f.raster.candidates) == 0:  # no free cell: nothing to draw
            return np.zeros((0, 2)), 0

        def draw(k: int) -> np.ndarray:
            return f.raster.draw_in_blocks(f.draw(problem.start, problem.goal, k, rng), rng)

        if self.min_spacing <= 0:
            return draw(n), n
        m = int(np.ceil(self.candidates * n))
        out = thin_to(draw(m), n, self.min_spacing)
        short = n - len(out)
        if short > 0:  # rare: too few spread draws; top up unthinned
            out, m = np.concatenate([out, draw(short)]), m + short
        return out, m

    def describe(self) -> dict:
        return {"name": self.name, "model": str(self.model.path), "kind": "map-fcn",
                "min_spacing": self.min_spacing, "candidates": self.candidates, "range": self.model.range,
                "dataset": self.model.dataset.get("path", "")}


def compute_features(model, domain) -> MapFeatures:
    """The map's raster and the network's coefficients at its candidate blocks."""
    import torch

    raster = rasterize(domain, model.config.cell_radii)
    with torch.inference_mode():
        coef = model.network(torch.from_numpy(raster.inputs)[None])[0].flatten(1)
        coef = coef[:, torch.from_numpy(raster.candidates)].numpy().astype(np.float32)
    return MapFeatures(raster, scaled_centres(raster), np.ascontiguousarray(coef))


def load_map_sampler(model_path, domain, name: str = "lego", min_spacing: float = 0.0,
                     candidates: float = 3.0) -> MapLearnedSampler:
    """The sampler of a map model for ``domain``; CheckpointError if the file is not a usable map
    model or the map is outside the model's range (the message says which limit)."""
    from lego_core.model.map_checkpoint import load_map_model

    model = load_map_model(model_path, shared=True)
    problem = model.range_problem(domain)
    if problem:
        raise CheckpointError(problem)
    return MapLearnedSampler(model, name=name, min_spacing=min_spacing, candidates=candidates)
