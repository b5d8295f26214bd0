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
