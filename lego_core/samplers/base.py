"""The sampler interface."""
from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from lego_core.problem import Problem

#: Precisions a learned sampler's neural decoder may run in (``Sampler.set_decoder_precision``;
#: samplers/learned.py DECODER_PRECISIONS holds each one's self-check tolerance); here, without
#: torch, so that configs (PlannerConfig.decoder_precision) can check a name.
DECODER_PRECISIONS = ("float32", "bfloat16")


def check_decoder_precision(precision: str, what: str = "decoder precision") -> str:
    """``precision`` if it is one of DECODER_PRECISIONS, else ValueError naming ``what`` (the one
    check every config and sampler that takes a precision uses)."""
    if precision not in DECODER_PRECISIONS:
        raise ValueError(f"{what} must be one of {list(DECODER_PRECISIONS)}, got {precision!r}")
    return precision


@dataclass
class SampleResult:
    states: np.ndarray  # (k, d) valid states, k <= n requested
    attempts: int  # candidate states drawn (including rejected ones)
    time_s: float
    rejected: int = 0  # candidates not returned: invalid, out of bounds, or surplus beyond n


class Sampler(ABC):
    """Draws valid states for a problem. Every sampler is deterministic given the rng it is handed."""

    name: str = "sampler"
    #: Samplers that look at start/goal (learned ones) say so; classic ones sample the world.
    uses_problem: bool = False
    #: Learned samplers draw ``learned_ratio`` of a roadmap, others all of it (registry.sampler_share).
    learned: bool = False
    #: Candidate budget: stop after max_attempts_factor * n candidates even if fewer than n are valid.
    max_attempts_factor: int = 50

    def sample(self, problem: Problem, n: int, rng: np.random.Generator) -> SampleResult:
        t0 = time.perf_counter()
        if n <= 0:
            return SampleResult(np.zeros((0, problem.domain.dim)), 0, 0.0)
        states, attempts = self._sample(problem, int(n), rng)
        states = np.asarray(states, dtype=float).reshape(-1, problem.domain.dim)[:n]
        return SampleResult(states, attempts, time.perf_counter() - t0, max(attempts - len(states), 0))

    def _collect(self, n: int, draw) -> tuple[np.ndarray, int]:
        """Call ``draw() -> (valid states, candidates used)`` until n states are valid or the
        candidate budget (max_attempts_factor * n) is spent; returns (states, candidates)."""
        out, got, attempts = [], 0, 0
        while got < n and attempts < self.max_attempts_factor * n:
            states, used = draw()
            out.append(states)
            got += len(states)
            attempts += used
        return np.concatenate(out), attempts

    @abstractmethod
    def _sample(self, problem: Problem, n: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
        """Return (up to n valid states, candidates drawn)."""

    def roadmap_split(self, num_samples: int, share: float) -> tuple[int, int]:
        """(states this sampler draws, the world's Halton vertices) for a roadmap of num_samples."""
        n_s = int(round(share * num_samples))
        return n_s, num_samples - n_s

    def set_decoder_precision(self, precision: str) -> str:
        """Run a neural decoder in ``precision`` (one of DECODER_PRECISIONS) if this sampler has one
        (the CVAE sampler does); returns the precision in use. Samplers without one (classic ones,
        the map model, whose per-query work is numpy) compute in float32/float64 and return
        "float32". ``Planner`` calls it with its ``PlannerConfig.decoder_precision``."""
        check_decoder_precision(precision)
        return "float32"

    def describe(self) -> dict:
        return {"name": self.name}
