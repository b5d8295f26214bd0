"""The engine's collector control: paused blocks and the frozen start-up heap."""

from __future__ import annotations

import gc

import pytest

from cleave.engine import freeze_heap
from cleave.engine._gc import paused


def test_paused_disables_the_collector_and_restores_it() -> None:
    assert gc.isenabled()
    with paused():
        assert not gc.isenabled()
        with paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()
    gc.disable()
    try:
        with paused():
            pass
        assert not gc.isenabled()  # a disabled collector stays disabled
    finally:
        gc.enable()


@pytest.mark.usefixtures("unfrozen")
def test_freeze_heap_moves_the_live_objects_out_of_collections() -> None:
    kept = [[i] for i in range(1000)]
    assert gc.get_freeze_count() == 0
    freeze_heap()
    assert gc.get_freeze_count() >= len(kept)
    young = sum(gc.get_count())
    assert young < 100  # the frozen ones are counted in no generation
    assert not any(obj is kept for obj in gc.get_objects(generation=2))
