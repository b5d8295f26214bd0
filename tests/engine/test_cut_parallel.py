"""The fast cut's triangle split over threads: the parts, joined, give exactly the
arrays of one part over every triangle (same order, same bytes) at any number of parts."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureRequest, fracture
from cleave.engine.cut import _cut_kernel as ck
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from tests.engine.conftest import centre, covering_scale, prepared
from tests.prep.conftest import CHEAP

Args = tuple[Any, ...]


def _cut_arguments(pm: PreparedMesh, pattern: str, radius: float | None) -> Args:
    """The arguments the fast cut hands :func:`ck.cut_in_parts` in a fracture of ``pm``."""
    seen: list[Args] = []
    real = ck.cut_in_parts

    def spy(*args: Any, **kwargs: Any) -> tuple[Any, ...]:
        seen.append(args)
        return real(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ck, "cut_in_parts", spy)
        request = FractureRequest(centre(pm), None, radius, covering_scale(pm), 1)
        result = fracture(pm, cleave_patterns.build(pattern), request)
    assert result.fallback is None, result.fallback
    assert len(seen) == 1
    return seen[0]


@cache
def _sphere(subdivisions: int) -> PreparedMesh:
    mesh = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.5)
    text = mesh.export(file_type="obj")
    assert isinstance(text, str)
    return prepare_mesh(text.encode(), "sphere.obj", CHEAP)


@cache
def _arguments(mesh: str, pattern: str, radius: float | None) -> Args:
    pm = prepared(f"{mesh}.obj") if mesh == "stanford-bunny" else _sphere(int(mesh.split("-")[1]))
    return _cut_arguments(pm, pattern, radius)


def _sequential(args: Args) -> tuple[Any, ...]:
    """One :func:`ck.cut_part` over every triangle, trimmed (no join): the sequential cut."""
    n = len(args[1])
    crossing = np.zeros(n, dtype=np.bool_)
    store, surface, edges, nk, code, _ = ck.cut_part(*args, 0, n, crossing)
    return (store[1][:nk], store[2][:nk], *surface, *edges, crossing, code)


def _even(n: int, parts: int) -> list[tuple[int, int]]:
    return [(n * i // parts, n * (i + 1) // parts) for i in range(parts)]


def _flat(out: tuple[Any, ...]) -> list[Any]:
    """``cut_in_parts``' result with its surface parts concatenated."""
    flat = list(out)
    for j in (2, 3, 4):
        flat[j] = np.concatenate(flat[j])
    return flat


def _assert_same(sequential: tuple[Any, ...], joined: list[Any]) -> None:
    assert len(sequential) == len(joined) == 12
    for j, (a, b) in enumerate(zip(sequential, joined, strict=True)):
        a, b = np.asarray(a), np.asarray(b)
        assert (a.dtype, a.shape) == (b.dtype, b.shape), j
        assert a.tobytes() == b.tobytes(), j


CASES = [
    ("stanford-bunny", "uniform-200", None),
    ("stanford-bunny", "uniform-200", 0.03),
    ("sphere-5", "uniform-200", None),
    ("sphere-5", "glass", None),
    ("sphere-5", "uniform-1000", None),  # the key table and edge rows outgrow their start
    ("sphere-2", "uniform-1000", None),  # the key rows and surface rows outgrow theirs
]


@pytest.mark.parametrize("parts", [1, 2, 3])
@pytest.mark.parametrize(("mesh", "pattern", "radius"), CASES)
def test_parts_join_into_the_sequential_cut(
    mesh: str, pattern: str, radius: float | None, parts: int
) -> None:
    args = _arguments(mesh, pattern, radius)
    sequential = _sequential(args)
    assert sequential[-1] == 0
    joined = _flat(ck.cut_in_parts(*args, ranges=_even(len(args[1]), parts)))
    _assert_same(sequential, joined)


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_the_engine_threads_give_the_sequential_cut(
    threads: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    args = _arguments("sphere-5", "uniform-200", None)
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", threads)
    monkeypatch.setattr(ck, "MIN_SPLIT_WORK", 0)  # the sphere is split at any size
    _assert_same(_sequential(args), _flat(ck.cut_in_parts(*args)))


def _grown(mesh: str, out: tuple[Any, ...], nv: int, nt: int) -> bool:
    """Whether the cut of ``nt`` triangles outgrew its first buffers (the key table and
    edge rows on ``sphere-5``, the key rows and surface rows on ``sphere-2``)."""
    if mesh == "sphere-5":
        return len(out[0]) - nv > 2048 and len(out[5]) > 4096
    return len(out[0]) > 2 * nv and len(out[2]) > nt + 1024


@pytest.mark.parametrize("mesh", ["sphere-5", "sphere-2"])
def test_uneven_parts_and_buffer_growth(mesh: str) -> None:
    """Parts of one triangle and one holding nearly all, whose buffers grow (the
    triangle that found one full redone) as the sequential cut's do."""
    args = _arguments(mesh, "uniform-1000", None)
    p, tris = args[0], args[1]
    n = len(tris)
    sequential = _sequential(args)
    assert _grown(mesh, sequential, len(p), n)
    ranges = [(0, 1), (1, n - 1), (n - 1, n)]
    _assert_same(sequential, _flat(ck.cut_in_parts(*args, ranges=ranges)))
    _assert_same(sequential, _flat(ck.cut_in_parts(*args, ranges=[(0, n // 5), (n // 5, n)])))
    crossing = np.zeros(n, dtype=np.bool_)
    store, surface, edges, nk, code, _ = ck.cut_part(*args, 1, n - 1, crossing)
    part = (store[1][:nk], None, surface[0], None, None, edges[0])
    assert code == 0 and _grown(mesh, part, len(p), n - 2)


def test_small_work_stays_in_one_part(monkeypatch: pytest.MonkeyPatch) -> None:
    """Few triangles, or an estimated work under ``MIN_SPLIT_WORK``, are cut in one part."""
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "2")
    small = _arguments("sphere-2", "uniform-1000", None)
    args = _arguments("sphere-5", "uniform-200", None)
    tris, labels, broken = args[1], args[2], args[12]
    work = ck.sampled_work(tris, labels, broken, ck.SAMPLE_STEP, ck.CLIP_COST)
    assert len(tris) < work < ck.MIN_SPLIT_WORK
    assert ck.part_ranges(tris, labels, broken) == [(0, len(tris))]
    assert len(ck.cut_in_parts(*args)[2]) == 1
    monkeypatch.setattr(ck, "MIN_SPLIT_WORK", work)
    assert len(ck.cut_in_parts(*args)[2]) == 2
    monkeypatch.setattr(ck, "MIN_SPLIT_WORK", 0)
    assert len(ck.cut_in_parts(*small)[2]) == 1  # 320 triangles
    monkeypatch.setenv("CLEAVE_ENGINE_THREADS", "1")
    assert len(ck.cut_in_parts(*args)[2]) == 1


def test_the_estimated_work_counts_the_clipped_triangles() -> None:
    args = _arguments("sphere-5", "uniform-1000", None)
    tris, labels, broken = args[1], args[2], args[12]
    clipped = int(_sequential(args)[10].sum())
    estimate = (ck.sampled_work(tris, labels, broken, 1, 1) - len(tris)) / clipped
    assert 0.9 < estimate < 1.3  # a few are clipped to nothing


def test_an_overflow_keeps_what_the_sequential_cut_had_when_it_stopped() -> None:
    """A part reporting a polygon-buffer overflow at triangle ``stop`` ends the join
    there: the later parts are dropped, and the triangles from ``stop`` on are not
    crossing."""
    args = _arguments("sphere-5", "uniform-200", None)
    p, tris = args[0], args[1]
    ranges = _even(len(tris), 3)
    crossing = np.zeros(len(tris), dtype=np.bool_)

    def cut() -> list[tuple[Any, ...]]:  # afresh: the join renumbers the parts in place
        return [ck.cut_part(*args, t0, t1, crossing) for t0, t1 in ranges]

    stop = ranges[1][1] - 10
    want = _flat(ck._joined(cut()[:2], crossing.copy(), len(p)))
    assert crossing[stop:].any()
    parts = cut()
    store, surface, edges, nk, _, _ = parts[1]
    parts[1] = (store, surface, edges, nk, 1, stop)
    got = _flat(ck._joined(parts, crossing, len(p)))
    assert got[-1] == 1 and not got[10][stop:].any()
    assert np.array_equal(got[10][:stop], want[10][:stop])
    for j in range(10):
        assert np.array_equal(got[j], want[j]), j
