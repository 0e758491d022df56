"""Shards of a dataset run: one file per finished task plus a manifest, so a run can be resumed.

A shard directory (``lego-dataset --out D.npz`` uses ``D.npz.shards/``) holds

  manifest.json        format, version, the run's config, its worlds (seeds / map sha256s) and tasks
  task-000012.json     the result of task 12 (``run_task``'s dict, arrays as lists; a run of several
                       schemes: {"schemes": {name: that dict}}, ``run_schemes_task``'s)

Every file is written to a temporary name and renamed, so a killed run leaves only whole files.
JSON keeps every float exactly (``repr`` round-trips), so a dataset merged from shards equals one
assembled in memory. ``open_shards(..., resume=True)`` refuses a directory made with another config
or other worlds, naming what differs.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from lego_core.data.atomic import write_atomically

SHARDS_FORMAT = "lego-dataset-shards"
SHARDS_VERSION = 1
MANIFEST = "manifest.json"
_ARRAY_KEYS = ("start", "goal", "condition", "targets")


class ShardError(ValueError):
    """A shard directory that belongs to another run, or one that cannot be read or written."""


def shard_dir_for(out: str | Path) -> Path:
    """The shard directory of the dataset file ``out``: ``OUT.shards`` next to it."""
    out = Path(out)
    return out.with_name(out.name + ".shards")


def _write_json_atomically(path: Path, data: dict) -> None:
    write_atomically(path, lambda f: json.dump(data, f, sort_keys=True, allow_nan=True), mode="w")


def _plain_result(result: dict) -> dict:
    if "schemes" in result:  # a multi-scheme task (generate.run_schemes_task): one result per scheme
        return {"schemes": {k: _plain_result(r) for k, r in result["schemes"].items()}}
    problems = [{k: (np.asarray(v).tolist() if k in _ARRAY_KEYS else v) for k, v in p.items()}
                for p in result["problems"]]
    return {**result, "problems": problems}


def _array_result(result: dict) -> dict:
    if "schemes" in result:
        return {"schemes": {k: _array_result(r) for k, r in result["schemes"].items()}}
    problems = []
    for p in result["problems"]:
        p = dict(p)
        if p.get("ok"):
            dim = len(p["start"])
            p["start"], p["goal"] = np.asarray(p["start"], np.float64), np.asarray(p["goal"], np.float64)
            p["condition"] = np.asarray(p["condition"], np.float64)
            p["targets"] = np.asarray(p["targets"], np.float32).reshape(-1, dim)
        problems.append(p)
    return {**result, "problems": problems}


class ShardStore:
    """The shard directory of one run: which tasks are finished, their results, new results."""

    def __init__(self, directory: Path, manifest: dict):
        self.directory = Path(directory)
        self.manifest = manifest

    def path(self, task_id: int) -> Path:
        return self.directory / f"task-{task_id:06d}.json"

    def finished(self) -> list[int]:
        """Ids of the tasks whose shard is complete (a shard written by this run's task list)."""
        return [t for t in range(self.manifest["tasks"]) if self.path(t).exists()]

    def write(self, task_id: int, result: dict) -> None:
        _write_json_atomically(self.path(task_id), {"task": task_id, "result": _plain_result(result)})

    def read(self, task_id: int) -> dict:
        path = self.path(task_id)
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise ShardError(f"cannot read shard {path} ({exc}); delete it to recompute that task") from None
        if not isinstance(data, dict) or data.get("task") != task_id or "result" not in data:
            raise ShardError(f"{path} is not the shard of task {task_id}; delete it to recompute that task")
        return _array_result(data["result"])

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{k}.")
        elif a != b:
            out.append(f"{prefix}{k}: {a!r} -> {b!r}")
    return out


def open_shards(directory: str | Path, config: dict, worlds: list[dict], tasks: list, resume: bool) -> ShardStore:
    """The shard store of a run with this config, worlds and task list.

    A fresh directory gets a manifest. An existing one is continued when ``resume`` is true and it
    was made by the same run (same config and worlds), and refused otherwise (ShardError)."""
    directory = Path(directory)
    manifest = {"format": SHARDS_FORMAT, "version": SHARDS_VERSION, "config": config, "worlds": worlds,
                "tasks": len(tasks), "task_problems": [[t.spec.index, list(t.problems)] for t in tasks]}
    manifest = json.loads(json.dumps(manifest))  # plain JSON types, as read back
    mpath = directory / MANIFEST
    if mpath.exists():
        if not resume:
            raise ShardError(f"{directory} holds the shards of an earlier run: continue it with --resume, "
                             "or delete the directory to start over")
        try:
            old = json.loads(mpath.read_text())
        except (OSError, ValueError) as exc:
            raise ShardError(f"cannot read {mpath} ({exc})") from None
        if old.get("format") != SHARDS_FORMAT or old.get("version") != SHARDS_VERSION:
            raise ShardError(f"{mpath} is not a version-{SHARDS_VERSION} {SHARDS_FORMAT} manifest")
        diff = _differences({k: old.get(k) for k in manifest}, manifest)
        if diff:
            raise ShardError(f"--resume: {directory} was made by another run ({'; '.join(diff[:5])}); "
                             "use the same options, or delete the directory to start over")
        return ShardStore(directory, old)
    if directory.exists() and any(directory.iterdir()):
        raise ShardError(f"{directory} exists and is not a shard directory (no {MANIFEST}); delete it or "
                         "choose another --out")
    directory.mkdir(parents=True, exist_ok=True)
    _write_json_atomically(mpath, manifest)
    return ShardStore(directory, manifest)


__all__ = ["ShardStore", "ShardError", "open_shards", "shard_dir_for", "MANIFEST"]
