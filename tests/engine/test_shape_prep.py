"""The serial preparation of the compound collision shapes (the concatenated meshes and
the slots' extra points) gives exactly what the plain per-fragment logic gives: the
references below are that logic written out (a numpy product of the inner points with
one cell's planes at a time, Python loops over fragments, slots and rows). On procedural
shapes the tests build (islands of one cell, absorbed islands, local fractures' remainder
with and without the hulls taken whole) and on the bunny when the real meshes are there."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
import trimesh

import cleave_patterns
from cleave.engine import FractureRequest, fracture
from cleave.engine.collision import _collision_kernel as kern
from cleave.engine.collision import shapes
from cleave.engine.collision.shapes import FragmentPart, HullSet, Regions
from cleave.engine.source.inside import inside_mesh, inside_surface
from cleave.engine.source.surface import Source
from cleave.prep import prepare_mesh
from cleave.prep.model import PreparedMesh
from cleave_patterns import PatternSpec
from tests.engine.conftest import prepared

Row = tuple[int, int, np.ndarray]


def _obj(mesh: trimesh.Trimesh, name: str) -> PreparedMesh:
    text = mesh.export(file_type="obj")
    assert isinstance(text, str)
    return prepare_mesh(text.encode(), f"{name}.obj")


def _box(size: tuple[float, float, float], at: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(size, trimesh.transformations.translation_matrix(at))


@cache
def _mesh(name: str) -> PreparedMesh:
    if name == "torus":
        return _obj(trimesh.creation.torus(0.4, 0.15, major_sections=48, minor_sections=24), name)
    if name == "sphere":
        return _obj(trimesh.creation.icosphere(3, 0.5), name)
    if name == "l-shape":
        parts = [_box((1.0, 0.3, 0.3), (0.35, 0, 0)), _box((0.3, 1.0, 0.3), (0, 0.35, 0))]
        return _obj(trimesh.boolean.union(parts, engine="manifold"), name)
    if name == "u-shape":  # two arms: a cell across the gap holds two islands
        parts = [
            _box((1.0, 0.2, 0.4), (0, 0.3, 0)),
            _box((1.0, 0.2, 0.4), (0, -0.3, 0)),
            _box((0.2, 0.8, 0.4), (-0.4, 0, 0)),
        ]
        return _obj(trimesh.boolean.union(parts, engine="manifold"), name)
    return prepared(f"{name}.obj")


@cache
def _shapes_args(name: str, cells: int, seed: int, local: bool) -> tuple[Any, ...]:
    """What the shapes' preparation is given in one fracture: ``(source, hull set,
    regions, touched, parts, fragment regions, direct)``."""
    pm = _mesh(name)
    lo, hi = pm.bounds
    if name == "stanford-bunny":
        pattern = cleave_patterns.build("uniform-200")
        impact, radius = np.array([0.0, 0.1, 0.0]), 0.03 if local else None
    else:
        pattern = cleave_patterns.generate(PatternSpec.create("uniform", cells, seed, "cube"))
        impact = lo + np.array([0.25 if local else 0.5, 0.5, 0.5]) * (hi - lo)
        radius = 0.5 * float(np.max(hi - lo)) if local else None
    seen: list[tuple[Any, ...]] = []
    original = shapes._shapes

    def spy(*args: Any, **kwargs: Any) -> Any:
        seen.append((*args[:6], args[7] if len(args) > 7 else kwargs.get("direct", False)))
        return original(*args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(shapes, "_shapes", spy)
        fracture(pm, pattern, FractureRequest(list(impact), radius=radius))
    assert len(seen) == 1
    return seen[0]


CASES = [
    ("u-shape", 8, 2, False),  # fragments sharing a cell; an absorbed island
    ("u-shape", 6, 1, False),
    ("torus", 48, 3, True),  # a remainder, its untouched hulls taken whole
    ("sphere", 48, 3, True),  # a remainder sharing regions; no hull corner inside
    ("l-shape", 48, 3, True),
]
BUNNY = [("stanford-bunny", 200, 0, False), ("stanford-bunny", 200, 0, True)]


def _owners(reg: Regions, fregs: list[np.ndarray]) -> np.ndarray:
    owners = np.zeros(len(reg.kind), dtype=np.int64)
    for ids in fregs:
        owners[ids] += 1
    return owners


def _simple(part: FragmentPart) -> bool:
    return part.cell >= 0 and not part.merged


def _ref_concat(parts: list[FragmentPart], ref: np.ndarray) -> tuple[np.ndarray, ...]:
    pos, tris, src, toff, voff = [], [], [], [0], [0]
    for p in parts:
        pos.append(p.mesh.positions - ref)
        tris.append(np.asarray(p.mesh.triangles, dtype=np.int64) + voff[-1])
        src.append(np.asarray(p.source_triangles, dtype=np.int64))
        voff.append(voff[-1] + len(p.mesh.positions))
        toff.append(toff[-1] + p.mesh.triangle_count)
    return (
        np.concatenate(pos),
        np.concatenate(tris),
        np.concatenate(src),
        np.array(toff, dtype=np.int64),
        np.array(voff, dtype=np.int64),
    )


def _ref_inner(
    hs: HullSet, reg: Regions, parts: list[FragmentPart], owners: np.ndarray
) -> list[Row]:
    rows: list[Row] = []
    if len(hs.inner_points) == 0:
        return rows
    for f, part in enumerate(parts):
        if not _simple(part):
            continue
        c = part.cell
        planes = reg.planes[reg.plane_off[c] : reg.plane_off[c + 1]]
        within = hs.inner_points @ planes[:, :3].T - planes[:, 3] <= hs.eps
        sel = np.flatnonzero(np.all(within, axis=1))
        if len(sel) and owners[c] > 1:
            points = hs.inner_points[sel] + hs.ref
            sel = sel[inside_surface(part.mesh.positions, part.mesh.triangles, points)]
        rows += [(f, int(hs.inner_hull[i]), hs.inner_points[i]) for i in sel.tolist()]
    return rows


def _ref_slots(
    hs: HullSet,
    reg: Regions,
    touched: np.ndarray,
    parts: list[FragmentPart],
    fregs: list[np.ndarray],
    direct: bool,
) -> list[tuple[int, int, int, int]]:
    slots = []
    for f, part in enumerate(parts):
        if _simple(part):
            continue
        for rl, r in enumerate(fregs[f].tolist()):
            kind = reg.kind[r]
            for j in range(hs.count):
                meets = bool(np.all(hs.hi[j] >= reg.lo[r]) and np.all(hs.lo[j] <= reg.hi[r]))
                wanted = (
                    kind == kern.OWN
                    or (kind == kern.SPLIT and touched[j])
                    or (kind == kern.WHOLE and not touched[j] and not direct)
                )
                if wanted and meets:
                    slots.append((f, j, r, rl * hs.count + j))
    return slots


def _ref_split(
    source: Source,
    hs: HullSet,
    reg: Regions,
    touched: np.ndarray,
    parts: list[FragmentPart],
    fregs: list[np.ndarray],
    owners: np.ndarray,
    direct: bool,
) -> list[Row]:
    slots = _ref_slots(hs, reg, touched, parts, fregs, direct)
    if not slots:
        return []
    kv, koff = shapes._slot_vertices(hs, reg, np.array(slots, dtype=np.int64))
    slot_of = [s for s in range(len(slots)) for _ in range(koff[s], koff[s + 1])]
    inside = _ref_inside(source, hs, parts, [slots[s] for s in slot_of], kv, owners)
    return [(slots[s][0], slots[s][3], kv[i]) for i, s in enumerate(slot_of) if inside[i]]


def _ref_inside(
    source: Source,
    hs: HullSet,
    parts: list[FragmentPart],
    rows: list[tuple[int, int, int, int]],
    kv: np.ndarray,
    owners: np.ndarray,
) -> list[bool]:
    """Per corner (with its slot's row), whether it is inside its fragment: inside the
    source for a region of one owner, else inside the fragment (its corners at once)."""
    inside = [False] * len(kv)
    alone = [i for i, row in enumerate(rows) if owners[row[2]] <= 1]
    if alone:
        for i, yes in zip(alone, inside_mesh(source, kv[alone] + hs.ref).tolist(), strict=True):
            inside[i] = yes
    for f in sorted({row[0] for row in rows if owners[row[2]] > 1}):
        mine = [i for i, row in enumerate(rows) if row[0] == f and owners[row[2]] > 1]
        mesh = parts[f].mesh
        found = inside_surface(mesh.positions, mesh.triangles, kv[mine] + hs.ref)
        for i, yes in zip(mine, found.tolist(), strict=True):
            inside[i] = yes
    return inside


def _ref_extra(args: tuple[Any, ...]) -> tuple[np.ndarray, ...]:
    source, hs, reg, touched, parts, fregs, direct = args
    owners = _owners(reg, fregs)
    rows = _ref_inner(hs, reg, parts, owners)
    rows += _ref_split(source, hs, reg, touched, parts, fregs, owners, direct)
    rows.sort(key=lambda r: r[0])
    counts = np.zeros(len(parts), dtype=np.int64)
    for f, _, _ in rows:
        counts[f] += 1
    off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    slot = np.array([r[1] for r in rows], dtype=np.int64)
    return off, slot, np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 3)


def _same(got: tuple[np.ndarray, ...], want: tuple[np.ndarray, ...]) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g.dtype == w.dtype and g.shape == w.shape
        assert g.flags.c_contiguous
        assert g.tobytes() == w.tobytes()


def _check(args: tuple[Any, ...]) -> None:
    hs, parts = args[1], args[4]
    _same(shapes._concat_meshes(parts, hs.ref), _ref_concat(parts, hs.ref))
    _same(shapes._extra_points(*args), _ref_extra(args))


@pytest.mark.parametrize("case", CASES)
def test_prep_matches_the_plain_logic(case: tuple[str, int, int, bool]) -> None:
    _check(_shapes_args(*case))


@pytest.mark.parametrize("case", BUNNY)
def test_prep_matches_the_plain_logic_on_the_bunny(case: tuple[str, int, int, bool]) -> None:
    _check(_shapes_args(*case))


def test_the_cases_reach_every_path() -> None:
    """Between them the procedural cases have inner corners of shared and unshared
    cells, slots in shared and unshared regions, with and without ``direct``, and a
    hull set without inner corners."""
    seen: set[str] = set()
    for case in CASES:
        _, hs, reg, touched, parts, fregs, direct = _shapes_args(*case)
        owners = _owners(reg, fregs)
        rows = _ref_inner(hs, reg, parts, owners)
        seen |= {"inner shared" for f, _, _ in rows if owners[parts[f].cell] > 1}
        seen |= {"inner alone" for f, _, _ in rows if owners[parts[f].cell] == 1}
        for _, _, r, _ in _ref_slots(hs, reg, touched, parts, fregs, direct):
            seen.add("slot shared" if owners[r] > 1 else "slot alone")
        seen |= {"direct"} if direct else set()
        seen |= {"no inner points"} if len(hs.inner_points) == 0 else set()
    want = {"inner shared", "inner alone", "slot shared", "slot alone", "direct"}
    assert seen >= want | {"no inner points"}


@pytest.mark.parametrize("limit", [1, 40, 1000])
def test_inner_corners_in_runs_of_cells(monkeypatch: pytest.MonkeyPatch, limit: int) -> None:
    """The products taken for a few cells at a time give the same corners."""
    _, hs, reg, _, parts, fregs, _ = _shapes_args("u-shape", 8, 2, False)
    owners = _owners(reg, fregs)
    want = shapes._inner_corners(hs, reg, parts, owners)
    monkeypatch.setattr(shapes, "PRODUCTS_AT_ONCE", limit)
    _same(shapes._inner_corners(hs, reg, parts, owners), want)
    rows = _ref_inner(hs, reg, parts, owners)
    assert [(f, s) for f, s, _ in rows] == list(
        zip(want[0].tolist(), want[1].tolist(), strict=True)
    )


def test_in_planes_pairs_is_the_numpy_test() -> None:
    """``products - offsets <= eps`` over each group's columns, as numpy decides it:
    ties at ``eps`` pass, NaN fails, an empty group takes every row."""
    rng = np.random.default_rng(5)
    products = rng.normal(size=(40, 30))
    offsets = rng.normal(size=30)
    products[::3] = products[1] = products[2] = offsets - 1.0  # inside every plane
    products[1, 4] = offsets[4] + 1e-3  # at eps exactly (eps is this difference)
    products[2, 5] = np.nan
    groups = np.array([0, 4, 4, 9, 17, 30], dtype=np.int64)
    eps = float(products[1, 4] - offsets[4])
    g, r = kern.in_planes_pairs(products, offsets, groups, eps)
    ok = products - offsets <= eps
    want = [
        (k, i)
        for k in range(len(groups) - 1)
        for i in range(len(products))
        if np.all(ok[i, groups[k] : groups[k + 1]])
    ]
    assert list(zip(g.tolist(), r.tolist(), strict=True)) == want
    assert len([k for k, _ in want if k == 1]) == len(products)
    assert (2, 1) in want and (0, 2) in want and (2, 2) not in want


def test_box_pairs_and_touched_are_the_all_axes_test() -> None:
    """Box pairs one axis at a time, as ``np.all`` over the last axis (touching boxes
    meet, NaN never), and the hulls a broken cell touches."""
    rng = np.random.default_rng(9)
    lo = rng.integers(0, 4, size=(30, 3)).astype(np.float64)
    hi = lo + rng.integers(0, 3, size=(30, 3))
    olo = rng.integers(0, 4, size=(20, 3)).astype(np.float64)
    ohi = olo + rng.integers(0, 3, size=(20, 3))
    lo[3, 1] = np.nan
    want = np.all(hi[:, None] >= olo[None], axis=2) & np.all(lo[:, None] <= ohi[None], axis=2)
    got = shapes._box_pairs(lo, hi, olo, ohi)
    assert got.dtype == np.bool_ and np.array_equal(got, want) and want.any() and not want.all()
    _, hs, reg, _, _, _, _ = _shapes_args("l-shape", 48, 3, True)
    n = len(reg.cell) - len(reg.outside) - 1
    for broken in (np.zeros(n, dtype=bool), rng.random(n) < 0.3, np.ones(n, dtype=bool)):
        b = np.flatnonzero(broken)
        hit = np.all(hs.hi[:, None, :] >= reg.lo[b][None], axis=2) & np.all(
            hs.lo[:, None, :] <= reg.hi[b][None], axis=2
        )
        assert np.array_equal(shapes._touched(hs, reg, broken), hit.any(axis=1))
