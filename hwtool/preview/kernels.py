"""Parallel and serial compilations of one numba loop, picked by the size of the work.

A ``parallel=True`` kernel wakes numba's thread pool on every call; on a busy
2-core machine that costs milliseconds (measured up to 20 ms per call), which
dominates for the many small meshes of a typical scene.  `kernel_pair` compiles
the same loop body twice -- with ``prange`` running in parallel, and as a plain
loop -- and `pick` takes the serial one below `SERIAL_BELOW` items.
"""

from __future__ import annotations

import types

from numba import njit

SERIAL_BELOW = 20_000


def kernel_pair(func):
    """(parallel, serial) njit(cache=True) versions of `func` (distinct names, distinct caches)."""
    serial = types.FunctionType(func.__code__, func.__globals__, func.__name__ + "_serial",
                                func.__defaults__, func.__closure__)
    serial.__qualname__ = func.__qualname__ + "_serial"
    serial.__module__ = func.__module__
    return njit(cache=True, parallel=True)(func), njit(cache=True)(serial)


def pick(pair, items: int):
    """The parallel kernel for `items` >= SERIAL_BELOW, else the serial one."""
    return pair[0] if items >= SERIAL_BELOW else pair[1]
