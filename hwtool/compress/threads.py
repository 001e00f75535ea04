"""Two threads for kernels that release the GIL: the encoder's frame halves, the importers'
posed frames.

The machine has two cores and the kernels are compiled with ``nogil``; one item runs on the
calling thread and the rest on one worker thread, when a core is likely free.  Which item
does what never depends on the threads, so the results are the same on any number of cores.
"""

from __future__ import annotations

import os
import threading

WORKER_NAME = "hwtool-frames"
HALF_MIN = 8
"""Fewer items than twice this are not split (`halves`): a thread's start costs more."""
_workers: dict = {}


def halves(count: int) -> list[tuple[int, int]]:
    """[start, end) of two contiguous halves of `count` items (the first one longer when odd),
    or of one piece when short: which items form a half depends on their number only."""
    if count < 2 * HALF_MIN:
        return [(0, count)]
    middle = (count + 1) // 2
    return [(0, middle), (middle, count)]


def both(fn, items: list) -> list:
    """[fn(item) for item in items], the first here and the others on the worker thread at
    the same time; the results in order, whichever finishes first.  On the worker thread
    itself, or when no core is likely free, one after the other."""
    if len(items) == 1 or threading.current_thread().name.startswith(WORKER_NAME) or not core_free():
        return [fn(item) for item in items]
    later = [worker().submit(fn, item) for item in items[1:]]
    first = fn(items[0])
    return [first] + [future.result() for future in later]


def core_free() -> bool:
    """Whether a second thread would likely get a core of its own: the load average over the
    last minute is under the core count less a half (as `make -l` limits its jobs).  On a
    2-core machine whose other core is busy, two threads took ~10 % more CPU than one and no
    less wall time; with a core free, the encoder's fields and layout took half the time."""
    try:
        return os.getloadavg()[0] < (os.cpu_count() or 1) - 0.5
    except (AttributeError, OSError):
        return True


def worker():
    """The second thread, one per process (a forked child gets its own: the parent's thread
    does not exist there)."""
    pid = os.getpid()
    if pid not in _workers:
        from concurrent.futures import ThreadPoolExecutor
        _workers.clear()
        _workers[pid] = ThreadPoolExecutor(max_workers=1, thread_name_prefix=WORKER_NAME)
    return _workers[pid]
