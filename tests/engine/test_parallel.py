"""The engine's thread split: ranges, errors, and byte-identical output at any thread count."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

import cleave_patterns
from cleave.api.config import Settings
from cleave.engine import FractureRequest, _parallel, fracture
from cleave.errors import SettingError
from tests.engine.conftest import centre, covering_scale, prepared


@pytest.mark.parametrize(("n", "parts"), [(0, 2), (1, 2), (7, 2), (10, 3), (5, 8)])
def test_split_even_covers_the_range_in_order(n: int, parts: int) -> None:
    ranges = _parallel.split_even(n, parts, min_size=1)
    flat = [i for lo, hi in ranges for i in range(lo, hi)]
    assert flat == list(range(n))
    assert all(hi > lo for lo, hi in ranges) or n == 0
    assert len(ranges) == max(1, min(parts, n))


def test_split_weighted_balances_and_covers() -> None:
    w = np.array([100, 1, 1, 1, 1, 1, 1, 100, 5, 5], dtype=np.int64)
    ranges = _parallel.split_weighted(w, 2, min_total=1)
    assert [i for lo, hi in ranges for i in range(lo, hi)] == list(range(len(w)))
    sums = [int(w[lo:hi].sum()) for lo, hi in ranges]
    assert len(ranges) == 2 and max(sums) <= 0.7 * w.sum()
    assert _parallel.split_weighted(np.zeros(0, dtype=np.int64), 2) == [(0, 0)]


def test_small_work_stays_in_one_part() -> None:
    assert _parallel.split_even(3000, 2, min_size=2048) == [(0, 3000)]
    assert _parallel.split_even(4096, 2, min_size=2048) == [(0, 2048), (2048, 4096)]
    w = np.full(10, 300, dtype=np.int64)
    assert _parallel.split_weighted(w, 2, min_total=2048) == [(0, 10)]
    assert len(_parallel.split_weighted(w, 2, min_total=1000)) == 2


def test_run_parts_runs_every_part_once_and_raises_a_parts_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "2")
    seen: list[int] = []
    lock = threading.Lock()

    def record(i: int) -> None:
        with lock:
            seen.append(i)

    _parallel.run_parts(record, [(i,) for i in range(5)])
    assert sorted(seen) == [0, 1, 2, 3, 4]
    assert _parallel.run_parts(lambda i: i * i, [(i,) for i in range(5)]) == [0, 1, 4, 9, 16]

    def fail(i: int) -> None:
        if i == 3:
            raise ValueError("part 3")

    with pytest.raises(ValueError, match="part 3"):
        _parallel.run_parts(fail, [(i,) for i in range(5)])


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_run_pulled_runs_every_part_once_in_part_order(
    monkeypatch: pytest.MonkeyPatch, threads: str
) -> None:
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", threads)
    runs: dict[int, int] = {}
    who: set[str] = set()
    lock = threading.Lock()
    last = threading.Event()

    def work(i: int) -> int:
        with lock:
            runs[i] = runs.get(i, 0) + 1
            who.add(threading.current_thread().name)
        if i == 11:
            last.set()
        elif i == 0 and threads != "1":
            # uneven parts: the first lasts until another thread has taken all the rest
            assert last.wait(10)
        return i * i

    assert _parallel.run_pulled(work, [(i,) for i in range(12)]) == [i * i for i in range(12)]
    assert runs == dict.fromkeys(range(12), 1)
    assert len(who) == 1 if threads == "1" else len(who) >= 2
    assert _parallel.run_pulled(work, []) == []


def test_run_pulled_raises_the_first_failing_part_after_the_others_finish(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "2")
    done: list[int] = []

    def fail(i: int) -> int:
        if i in (2, 5):
            raise ValueError(f"part {i}")
        done.append(i)
        return i

    with pytest.raises(ValueError, match="part 2"):
        _parallel.run_pulled(fail, [(i,) for i in range(8)])
    assert sorted(done) == [0, 1, 3, 4, 6, 7]


@pytest.mark.parametrize("raw", ["1", "2", "3"])
def test_engine_threads_setting(monkeypatch: pytest.MonkeyPatch, raw: str) -> None:
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", raw)
    assert _parallel.engine_threads() == int(raw)


@pytest.mark.parametrize("raw", ["lots", "", "2.5", "-1"])
def test_a_bad_engine_threads_setting_is_refused(monkeypatch: pytest.MonkeyPatch, raw: str) -> None:
    """Refused as the service's settings refuse it, never taken for one thread."""
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", raw)
    with pytest.raises(SettingError, match="CLEAVE_ENGINE_THREADS"):
        _parallel.engine_threads()
    with pytest.raises(SettingError, match="CLEAVE_ENGINE_THREADS"):
        Settings.from_env({"CLEAVE_ENGINE_THREADS": raw})


def test_zero_or_unset_engine_threads_means_the_cores(monkeypatch: pytest.MonkeyPatch) -> None:
    cores = max(1, min(os.cpu_count() or 1, 8))
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "0")
    assert _parallel.engine_threads() == cores
    monkeypatch.delenv("CLEAVE_ENGINE_THREADS")
    assert _parallel.engine_threads() == cores
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "50")
    assert _parallel.engine_threads() == 8


def test_fracture_bytes_do_not_depend_on_the_thread_count(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Also a local fracture: its remainder's shapes are shared by the threads."""
    pm = prepared("spot.obj")
    pattern = cleave_patterns.build("uniform-200")
    size = float(np.max(np.subtract(*pm.bounds[::-1])))
    requests = [
        FractureRequest(centre(pm), None, None, covering_scale(pm) / 2, 3),
        FractureRequest(centre(pm), None, 0.15 * size, None, 4),
    ]
    for request in requests:
        out = []
        for threads in ("1", "2", "3"):
            monkeypatch.setenv("CLEAVE_ENGINE_THREADS", threads)
            r = fracture(pm, pattern, request)
            assert not r.fallback
            out.append(r.to_glb())
        assert out[0] == out[1] == out[2]


def test_set_engine_threads_overrides_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "3")
    try:
        _parallel.set_engine_threads(1)
        assert _parallel.engine_threads() == 1
        _parallel.set_engine_threads(50)
        assert _parallel.engine_threads() == 8
    finally:
        _parallel.set_engine_threads(None)
    assert _parallel.engine_threads() == 3


def test_one_engine_thread_runs_the_parts_in_order_without_a_pool(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(_parallel, "_pool", None)
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "1")
    seen: list[int] = []
    _parallel.run_parts(seen.append, [(i,) for i in range(4)])
    assert seen == [0, 1, 2, 3]
    assert _parallel._pool is None


def test_concurrent_fractures_give_the_bytes_of_sequential_ones(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Requests on several worker threads share the engine's threads (parts no thread
    has started are run by their caller): the same bytes as one at a time."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "2")
    pm = prepared("spot.obj")
    patterns = [cleave_patterns.build(n) for n in ("uniform-64", "glass", "bricks")]

    def one(i: int) -> bytes:
        return fracture(
            pm, patterns[i % 3], FractureRequest(centre(pm), None, None, None, i)
        ).to_glb()

    sequential = [one(i) for i in range(6)]
    with ThreadPoolExecutor(3) as pool:
        concurrent = list(pool.map(one, range(6)))
    assert concurrent == sequential


def test_a_process_with_the_engine_runs_blas_on_one_thread() -> None:
    """numpy's OpenBLAS would start its own threads for a large product (and spin on
    the cores the engine's threads need); importing the engine limits it to one."""
    from threadpoolctl import threadpool_info

    import cleave.engine  # noqa: F401

    blas = [lib for lib in threadpool_info() if lib["user_api"] == "blas"]
    assert blas, "numpy's BLAS is not seen"
    assert all(lib["num_threads"] == 1 for lib in blas), blas
