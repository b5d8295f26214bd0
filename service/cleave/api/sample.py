"""The sample mesh the service seeds its store with: a procedurally generated closed
"rock" (a displaced icosphere), made by this code so every checkout has the same bytes.
"""

from __future__ import annotations

import numpy as np

SAMPLE_NAME = "sample"
SAMPLE_FILENAME = "sample-rock.obj"
#: The warm-up's finer rock (20,480 triangles): enough for a triangle cut in parts.
FINE_SUBDIVISIONS = 5


def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    t = (1.0 + 5.0**0.5) / 2.0
    verts = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]  # fmt: skip
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]  # fmt: skip
    pts = [np.array(v, dtype=np.float64) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        cache: dict[tuple[int, int], int] = {}

        def mid(a: int, b: int, cache: dict[tuple[int, int], int] = cache) -> int:
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = pts[a] + pts[b]
                pts.append(m / np.linalg.norm(m))
                cache[key] = len(pts) - 1
            return cache[key]

        new = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    return np.array(pts), np.array(faces, dtype=np.int64)


def sample_obj(subdivisions: int = 3) -> bytes:
    """The sample rock as OBJ bytes: 1280 triangles, closed, outward-wound, with UVs."""
    unit, faces = _icosphere(subdivisions)
    x, y, z = unit[:, 0], unit[:, 1], unit[:, 2]
    bump = 0.12 * np.sin(3.0 * x + 0.5) * np.sin(2.0 * y + 1.0) * np.cos(2.5 * z)
    radius = 1.0 + bump + 0.05 * np.cos(5.0 * x * y)
    pos = unit * radius[:, None] * np.array([1.0, 0.8, 0.7])
    u = 0.5 + np.arctan2(y, x) / (2 * np.pi)
    v = 0.5 + np.arcsin(np.clip(z, -1.0, 1.0)) / np.pi
    lines = ["# Cleave sample mesh: a procedurally generated rock", "o rock"]
    lines += [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in pos]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in zip(u, v, strict=True)]
    lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in faces]
    return ("\n".join(lines) + "\n").encode()
