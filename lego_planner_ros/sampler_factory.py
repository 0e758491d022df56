"""The one place the node turns a ``sampler`` / ``model_path`` parameter pair into a lego_core sampler.

Learned samplers (``lego``, ``sp``) come from ``lego_core.samplers.learned.load_learned_sampler(model_path,
domain)``, which conditions the CVAE on the map as the model expects (start/goal in the map's
normalized frame, the occupancy grid of the size in its checkpoint) and raises with a clear message when the model is missing or
unsuitable (including a model trained on another map). When that fails the node falls back
to Halton sampling, and ``make_sampler`` says why in its note; the node logs the note once and
reports ``halton(fallback)`` as the sampler in every PlanStats.
"""
from __future__ import annotations

from pathlib import Path

from lego_core.samplers.base import Sampler
from lego_core.samplers.classic import HaltonSampler, make_classic_sampler

from lego_planner_ros.params import LEARNED_SAMPLERS

FALLBACK_LABEL = "halton(fallback)"
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def resolve_model_path(model_path: str) -> Path | None:
    """The model file: absolute as given; relative in the working directory, then the project directory,
    then (with a full ROS install) the lego_planner_ros package share directory. None if not found."""
    if not model_path:
        return None
    p = Path(model_path).expanduser()
    candidates = [p] if p.is_absolute() else [Path.cwd() / p, PROJECT_ROOT / p]
    if not p.is_absolute():
        try:  # optional: only present with a full ROS install
            from ament_index_python.packages import get_package_share_directory

            candidates.append(Path(get_package_share_directory("lego_planner_ros")) / p)
        except Exception:  # noqa: BLE001 - any failure just means "not there"
            pass
    for c in candidates:
        if c.is_file():
            return c
    return None


def make_sampler(name: str, model_path: str, domain, min_spacing: float = 0.0) -> tuple[Sampler, str | None]:
    """(sampler, note): the sampler to plan with, and None or why a learned sampler fell back to Halton.

    Classic names (halton, uniform, gaussian, rbb, maprm, wis) never fall back; an unknown name raises
    ValueError (the node validates names before it gets here).
    """
    if name not in LEARNED_SAMPLERS:
        return make_classic_sampler(name), None
    path = resolve_model_path(model_path)
    if path is None:
        where = f"'{model_path}'" if model_path else "(model_path is empty)"
        dirs = [] if not model_path or Path(model_path).is_absolute() else list(dict.fromkeys([Path.cwd(), PROJECT_ROOT]))
        looked = f" (looked in {', '.join(map(str, dirs))})" if dirs else ""
        return HaltonSampler(), (f"sampler '{name}': model file {where} not found{looked}; "
                                 "falling back to Halton sampling")
    try:
        from lego_core.samplers.learned import load_learned_sampler
    except ModuleNotFoundError as exc:
        return HaltonSampler(), (f"sampler '{name}': lego_core has no learned samplers yet "
                                 f"({exc}); falling back to Halton sampling")
    except Exception as exc:  # noqa: BLE001 - e.g. a broken torch install
        return HaltonSampler(), (f"sampler '{name}': cannot import lego_core.samplers.learned "
                                 f"({type(exc).__name__}: {exc}); falling back to Halton sampling")
    try:
        sampler = load_learned_sampler(str(path), domain, name=name, min_spacing=min_spacing)
    except Exception as exc:  # noqa: BLE001 - any problem with the model means the fallback
        return HaltonSampler(), (f"sampler '{name}': cannot use model {path}: {type(exc).__name__}: {exc}; "
                                 "falling back to Halton sampling")
    if sampler is None:
        return HaltonSampler(), f"sampler '{name}': loading {path} gave no sampler; falling back to Halton sampling"
    return sampler, None


def sampler_label(sampler: Sampler, note: str | None) -> str:
    """The name PlanStats.sampler reports."""
    return FALLBACK_LABEL if note else str(getattr(sampler, "name", type(sampler).__name__))
