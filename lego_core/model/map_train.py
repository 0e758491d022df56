"""Training and fine-tuning of the map model (``map_fcn``) on LEGO targets extracted on maps.

Material (``map_worlds``): for every world of a map dataset (``genmap`` generated maps, or the
map files of ``lego-dataset --maps``), its raster at the robot's scale (``map_raster``) and, per
problem, start, goal and the target nodes as a distribution over candidate blocks (each target's
block, or with ``target_blur`` its 3x3 neighbourhood weighted 4/2/1, restricted to blocks with
free cells, normalized per problem).

Loss of a problem: the cross entropy of that target distribution under the model's softmax over
the map's candidate blocks. A step is one world with up to ``problems_per_step`` of its problems
(one convolution of the map, then one cheap logit map per problem); Adam; the weights of the
epoch with the lowest held-out loss are kept. The held-out loss is reported next to the loss of
the free-area-uniform distribution over blocks (what Halton-like sampling puts on a block): the
gap is how much better than uniform the model places LEGO's nodes, in nats per target.

Seeded: one seed gives the same weights on the CPU run after run.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from lego_core.model.map_fcn import MapFCN, MapFCNConfig
from lego_core.model.map_raster import MapRaster, query_features, rasterize

_BLUR = np.array([[1, 2, 1], [2, 4, 2], [1, 2, 1]], np.float64) / 16.0


@dataclass
class MapProblem:
    start: np.ndarray
    goal: np.ndarray
    #: target distribution over the world's candidate blocks (positions into raster.candidates)
    target_index: np.ndarray
    target_weight: np.ndarray


@dataclass
class MapWorld:
    world: int
    raster: MapRaster
    problems: list[MapProblem] = field(default_factory=list)
    #: -log of the free-area-uniform block distribution, per candidate (the baseline)
    uniform_nll: np.ndarray | None = None


def target_distribution(raster: MapRaster, targets: np.ndarray, blur: bool) -> tuple[np.ndarray, np.ndarray]:
    """(candidate positions, weights summing to 1) of target nodes ``targets`` (world coordinates)."""
    flat = raster.blocks_of(targets)
    hb, wb = raster.shape
    if blur:
        rows, cols = np.divmod(flat, wb)
        dr, dc = np.mgrid[-1:2, -1:2]
        rr, cc = rows[:, None] + dr.ravel(), cols[:, None] + dc.ravel()
        w = np.broadcast_to(_BLUR.ravel(), rr.shape).copy()
        inside = (rr >= 0) & (rr < hb) & (cc >= 0) & (cc < wb)
        flat_n = np.where(inside, rr * wb + cc, -1)
    else:
        flat_n, w = flat[:, None], np.ones((len(flat), 1))
    pos = np.searchsorted(raster.candidates, flat_n)
    pos = np.minimum(pos, len(raster.candidates) - 1)
    ok = (flat_n >= 0) & (raster.candidates[pos] == flat_n)
    w = np.where(ok, w, 0.0)
    per_target = w.sum(axis=1, keepdims=True)
    keep = per_target[:, 0] > 0
    w = w[keep] / per_target[keep] / max(int(keep.sum()), 1)
    idx, inv = np.unique(pos[keep][ok[keep]], return_inverse=True)
    weight = np.bincount(inv, weights=w[ok[keep]], minlength=len(idx))
    return idx.astype(np.int64), weight.astype(np.float32)


def map_worlds(ds, config: MapFCNConfig, worlds=None) -> list[MapWorld]:
    """Training material of a map dataset (``data.dataset.Dataset``), worlds rebuilt from its metadata."""
    out = []
    for w in (np.unique(ds.problem_world) if worlds is None else worlds):
        domain = ds.world(int(w))
        if getattr(domain, "name", "") != "occupancy":
            raise ValueError(f"world {w} of the dataset is a '{domain.name}' domain, not an occupancy map")
        mw = world_material(domain, config)
        mw.world = int(w)
        for p in np.flatnonzero(ds.problem_world == w):
            rows = ds.row_problem == p
            if not rows.any():
                continue
            targets = domain.denormalize(ds.X[rows].astype(np.float64))
            idx, weight = target_distribution(mw.raster, targets, config.target_blur)
            if len(idx):
                mw.problems.append(MapProblem(ds.problem_start[p], ds.problem_goal[p], idx, weight))
        if mw.problems:
            out.append(mw)
    return out


def world_material(domain, config: MapFCNConfig) -> MapWorld:
    raster = rasterize(domain, config.cell_radii)
    counts = np.diff(raster.offsets).astype(np.float64)
    return MapWorld(-1, raster, [], -np.log(counts / counts.sum()))


@dataclass
class MapTrainResult:
    network: MapFCN
    history: list[dict]
    best_epoch: int
    best_val_loss: float
    val_uniform_loss: float
    time_s: float
    stopped_early: bool = False


def _problem_losses(net: MapFCN, world: MapWorld, problems: list[MapProblem]) -> torch.Tensor:
    r = world.raster
    coef = net(torch.from_numpy(r.inputs)[None])[0].flatten(1)
    coef = coef[:, torch.from_numpy(r.candidates)]
    losses = []
    for p in problems:
        phi = torch.from_numpy(query_features(r, p.start, p.goal))
        logp = torch.log_softmax((phi * coef).sum(0), dim=0)
        losses.append(-(torch.from_numpy(p.target_weight) * logp[torch.from_numpy(p.target_index)]).sum())
    return torch.stack(losses)


def uniform_loss(worlds: list[MapWorld]) -> float:
    """Mean per-problem cross entropy of the free-area-uniform block distribution."""
    vals = [float((p.target_weight * w.uniform_nll[p.target_index]).sum()) for w in worlds for p in w.problems]
    return float(np.mean(vals)) if vals else math.nan


@torch.no_grad()
def evaluate(net: MapFCN, worlds: list[MapWorld]) -> float:
    """Mean per-problem cross entropy of the model on ``worlds``."""
    net.eval()
    vals = [float(v) for w in worlds for v in _problem_losses(net, w, w.problems)]
    return float(np.mean(vals)) if vals else math.nan


def train_map_model(train: list[MapWorld], val: list[MapWorld], config: MapFCNConfig, init: MapFCN | None = None,
                    problems_per_step: int = 8, threads: int | None = None, progress: bool = False,
                    max_time_s: float | None = None) -> MapTrainResult:
    """Fit (or, with ``init``, fine-tune a copy of) the map model; keeps the best held-out epoch.

    ``max_time_s``: stop after the epoch that passes this budget (fine-tuning in bounded time)."""
    t0 = time.perf_counter()
    if not any(w.problems for w in train):
        raise ValueError("no training problems with targets")
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    if threads:
        torch.set_num_threads(threads)
    net = MapFCN(config)
    if init is not None:
        net.load_state_dict(init.state_dict())
    opt = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    steps = [(wi, s) for wi, w in enumerate(train) for s in range(0, len(w.problems), problems_per_step)]
    val_set = val or train
    best = (evaluate(net, val_set), 0, {k: v.clone() for k, v in net.state_dict().items()})
    history = [{"epoch": 0, "train_loss": math.nan, "val_loss": best[0]}]
    stale, stopped = 0, False
    for epoch in range(1, config.epochs + 1):
        net.train()
        total, count = 0.0, 0
        for i in rng.permutation(len(steps)):
            wi, s = steps[i]
            w = train[wi]
            loss = _problem_losses(net, w, w.problems[s:s + problems_per_step]).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += loss.item() * len(w.problems[s:s + problems_per_step])
            count += len(w.problems[s:s + problems_per_step])
        val_loss = evaluate(net, val_set)
        history.append({"epoch": epoch, "train_loss": total / max(count, 1), "val_loss": val_loss,
                        "time_s": time.perf_counter() - t0})
        if progress:
            print(f"epoch {epoch}: train {total / max(count, 1):.4f}  held-out {val_loss:.4f}", flush=True)
        if math.isfinite(val_loss) and val_loss < best[0] - 1e-5:
            best, stale = (val_loss, epoch, {k: v.clone() for k, v in net.state_dict().items()}), 0
        else:
            stale += 1
        if stale >= config.patience:
            stopped = True
            break
        if max_time_s is not None and time.perf_counter() - t0 > max_time_s:
            stopped = True
            break
    net.load_state_dict(best[2])
    net.eval()
    return MapTrainResult(net, history, best[1], best[0], uniform_loss(val_set), time.perf_counter() - t0, stopped)


def split_worlds(worlds: list[MapWorld], val_fraction: float, seed: int) -> tuple[list[MapWorld], list[MapWorld]]:
    """(train, held out): whole worlds when there are >= 5, else problems of each world."""
    rng = np.random.default_rng(seed)
    if len(worlds) >= 5:
        n_val = max(1, int(round(val_fraction * len(worlds)))) if val_fraction > 0 else 0
        order = rng.permutation(len(worlds))
        held = set(order[:n_val].tolist())
        return [w for i, w in enumerate(worlds) if i not in held], [w for i, w in enumerate(worlds) if i in held]
    train, val = [], []
    for w in worlds:
        order = rng.permutation(len(w.problems))
        n_val = max(1, int(round(val_fraction * len(order)))) if val_fraction > 0 and len(order) > 1 else 0
        val_p = [w.problems[i] for i in order[:n_val]]
        train_p = [w.problems[i] for i in order[n_val:]]
        train.append(MapWorld(w.world, w.raster, train_p, w.uniform_nll))
        if val_p:
            val.append(MapWorld(w.world, w.raster, val_p, w.uniform_nll))
    return train, val
