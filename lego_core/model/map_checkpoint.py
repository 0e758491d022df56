"""Checkpoints of the map-agnostic model (format ``lego-mapfcn/1``) and the range they are valid in.

A map model is not tied to one map (the CVAE map models carry a map fingerprint and refuse every
other map); it is tied to the conditions it was trained under, recorded as its *range*:
  * ``resolution`` [lo, hi] m per cell and ``robot_radius`` [lo, hi] m: the generated training
    maps' ranges (a fine-tuned model adds its map's values); outside them the block scale or the
    inflation the network sees is one it never saw;
  * ``frame``: the map frame the model understands: axis-aligned (origin yaw 0; rotated origins
    are refused by the domain anyway), any translation (the network is convolutional), any size
    up to ``max_blocks`` blocks (the per-map convolution's time and memory);
  * the domain kind: occupancy maps.
``MapModel.range_problem(domain)`` says why a map is out of range (None: in range); the sampler
registry turns that into the Halton fallback with the reason, which the CLI and the node log.

The payload is plain data (``torch.load(weights_only=True)``): format, state_dict, model_config,
channels and query features (the input layout), range, dataset provenance, training summary,
code version.
"""
from __future__ import annotations

from pathlib import Path

from lego_core.model.checkpoint import CheckpointError, FileCache, _plain, read_payload, write_payload
from lego_core.model.map_fcn import MapFCN, MapFCNConfig
from lego_core.model.map_raster import CHANNELS, QUERY_FEATURES, block_size

FORMAT = "lego-mapfcn/1"
#: the per-map convolution's limit (its time and memory: at load ~8 on this project's 2-core machine,
#: 250k blocks took 1.0 s and ~400 MB, 1M blocks 4.6 s and ~800 MB); 250k blocks: 50 m x 50 m at a
#: robot radius of 0.2 m, 100 m x 100 m at 0.4 m. Larger maps get Halton sampling, with the reason.
MAX_BLOCKS = 250_000
FRAME = {"origin_yaw": 0.0, "translation": "any", "axes": "map cells, row 0 at the origin (nav_msgs)"}
_REQUIRED = ("format", "state_dict", "model_config", "channels", "query_features", "range")


def model_range(resolution, robot_radius, max_blocks: int = MAX_BLOCKS) -> dict:
    lo_res, hi_res = (float(v) for v in resolution)
    lo_r, hi_r = (float(v) for v in robot_radius)
    return {"domain": "occupancy", "resolution": [lo_res, hi_res], "robot_radius": [lo_r, hi_r],
            "frame": dict(FRAME), "max_blocks": int(max_blocks)}


def widen_range(rng: dict, resolution: float, robot_radius: float) -> dict:
    """``rng`` grown to include one map's resolution and robot radius (after fine-tuning on it)."""
    res, rad = rng["resolution"], rng["robot_radius"]
    return model_range([min(res[0], resolution), max(res[1], resolution)],
                       [min(rad[0], robot_radius), max(rad[1], robot_radius)], rng.get("max_blocks", MAX_BLOCKS))


class MapModel:
    """A loaded map model: the network (eval mode), its config, range and provenance."""

    def __init__(self, payload: dict, path: Path | None):
        self.path = path
        try:
            self.config = MapFCNConfig.from_dict(payload["model_config"])
        except (TypeError, ValueError) as exc:
            raise CheckpointError(f"{path}: unusable map model config: {exc}") from None
        if list(payload["channels"]) != list(CHANNELS) or list(payload["query_features"]) != list(QUERY_FEATURES):
            raise CheckpointError(f"{path}: the model's inputs ({payload['channels']}, {payload['query_features']}) "
                                  f"are not this code's ({list(CHANNELS)}, {list(QUERY_FEATURES)})")
        self.network = MapFCN(self.config)
        try:
            self.network.load_state_dict(payload["state_dict"])
        except (RuntimeError, KeyError) as exc:
            raise CheckpointError(f"{path}: weights do not fit the stored model config: {exc}") from None
        self.network.eval()
        self.range = dict(payload["range"])
        self.dataset = dict(payload.get("dataset") or {})
        self.training = dict(payload.get("training") or {})
        self.code_version = str(payload.get("code_version", ""))

    def range_problem(self, domain) -> str | None:
        """Why ``domain`` is outside the model's range, or None when the model may be used on it."""
        where = f"model {self.path}" if self.path else "the map model"
        if getattr(domain, "name", "") != self.range.get("domain", "occupancy"):
            return f"{where} is for occupancy maps, not the '{getattr(domain, 'name', '?')}' domain"
        res, rad = float(domain.resolution), float(domain.robot_radius)
        lo, hi = self.range["resolution"]
        if not lo - 1e-9 <= res <= hi + 1e-9:
            return f"map resolution {res:g} m is outside {where}'s range [{lo:g}, {hi:g}] m"
        lo, hi = self.range["robot_radius"]
        if not lo - 1e-9 <= rad <= hi + 1e-9:
            return f"robot radius {rad:g} m is outside {where}'s range [{lo:g}, {hi:g}] m"
        yaw = float(domain.origin[2]) if len(domain.origin) > 2 else 0.0
        if abs(yaw - float(self.range["frame"].get("origin_yaw", 0.0))) > 1e-6:
            return f"map origin yaw {yaw:g} is not {where}'s frame (axis-aligned maps)"
        k = block_size(res, rad, self.config.cell_radii)
        h, w = domain.grid.shape
        blocks = (-(-h // k)) * (-(-w // k))
        if blocks > int(self.range.get("max_blocks", MAX_BLOCKS)):
            return f"map of {blocks} blocks exceeds {where}'s limit of {self.range['max_blocks']}"
        return None


def save_map_model(path: str | Path, network: MapFCN, *, model_range: dict, dataset: dict, training: dict) -> None:
    from lego_core import __version__

    write_payload(path, {
        "format": FORMAT,
        "state_dict": {k: v.detach().cpu() for k, v in network.state_dict().items()},
        "model_config": network.config.to_dict(),
        "channels": list(CHANNELS), "query_features": list(QUERY_FEATURES),
        "range": _plain(model_range), "dataset": _plain(dataset), "training": _plain(training),
        "code_version": __version__,
    })


_shared = FileCache(8)  # MapModel per checkpoint file, for load_map_model(shared=True)


def load_map_model(path: str | Path, shared: bool = False) -> MapModel:
    """Load a map model with ``weights_only=True``; CheckpointError with the reason on any problem.
    ``shared``: one loaded copy per unchanged file, for read-only users (samplers); never for training."""
    path = Path(path)
    if shared:
        return _shared.get(path, lambda: load_map_model(path))
    payload = read_payload(path)
    if payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a map model (format {payload.get('format')!r}, expected {FORMAT!r})")
    missing = [k for k in _REQUIRED if k not in payload]
    if missing:
        raise CheckpointError(f"{path}: map model checkpoint lacks {missing}")
    return MapModel(payload, path)
