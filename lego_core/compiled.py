"""The project's compiled kernels' one switch: numba when it is installed, plain Python when not.

``njit``: ``numba.njit(cache=True, nogil=True)`` (machine code cached beside the module or in
numba's cache directory, so a process loads it instead of compiling; ``nogil`` so a kernel does
not hold the node's GIL), or the function unchanged without numba. ``numba``: the module or None.
Each kernel module keeps its own ``AVAILABLE`` flag (tests switch one off to exercise its numpy
path) and compiles its kernels at import (its ``_warm``), so no query pays the JIT.
"""
from __future__ import annotations

try:
    import numba
except ImportError:  # pragma: no cover - depends on the installation
    numba = None


def njit(fn):
    """``fn`` compiled by numba (cached, GIL released), or ``fn`` itself without numba."""
    return numba.njit(cache=True, nogil=True)(fn) if numba is not None else fn
