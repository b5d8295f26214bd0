"""Pausing Python's cyclic garbage collector around allocation-heavy engine steps.

The engine makes many short-lived containers and almost no reference cycles; collections
triggered in the middle of a request would only rescan the live heap.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def paused() -> Iterator[None]:
    """Disable the cyclic collector for the block (restored afterwards)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def freeze_heap() -> None:
    """Collect once, then move every object alive now (modules, caches, what a warm-up
    made) to the collector's permanent generation: the collections requests trigger
    then scan only what requests make (a full collection of a warm service's heap takes
    tens of milliseconds, inside whichever request triggers it)."""
    gc.collect()
    gc.freeze()
