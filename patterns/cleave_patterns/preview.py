"""PNG preview of a pattern: an exploded 3-D view and two slices through the impact.

A small software renderer (numpy + Pillow): faces are flat-shaded, back faces
culled and the rest painted far to near; every cell keeps one colour across panels.
"""

from __future__ import annotations

import colorsys
import io
import math

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from cleave_patterns.pattern import Pattern

FloatArray = NDArray[np.float64]

_BACKGROUND = (246, 246, 243)
_INK = (40, 40, 40)
_SUPERSAMPLE = 2


def cell_colours(count: int) -> NDArray[np.float64]:
    """A distinct, stable colour (RGB in 0…1) per cell (golden-ratio hues)."""
    out = np.empty((count, 3))
    for i in range(count):
        hue = (0.13 + i * 0.6180339887) % 1.0
        sat = 0.45 + 0.25 * ((i * 7) % 3) / 2
        out[i] = colorsys.hsv_to_rgb(hue, sat, 0.95)
    return out


def _view_matrix(yaw_deg: float = 35.0, pitch_deg: float = 25.0) -> FloatArray:
    """Rows: screen x, screen y (up), depth (towards the viewer)."""
    yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
    # Look at the pattern from the impact side, slightly from above and to the side:
    # +z (into the object) points away from the viewer.
    rz = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    base = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])  # viewer on -z side
    rx = np.array(
        [[1, 0, 0], [0, math.cos(pitch), -math.sin(pitch)], [0, math.sin(pitch), math.cos(pitch)]]
    )
    return np.asarray(rx @ base @ rz)


def _font(px: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=px)
    except (TypeError, OSError):  # Pillow without FreeType
        return ImageFont.load_default()


def render_png(pattern: Pattern, height: int = 900) -> bytes:
    """The preview as PNG bytes: exploded view | slice z=0 | slice y=0."""
    s = _SUPERSAMPLE
    h = height * s
    panel = h
    width = panel + 2 * (panel // 2)
    img = Image.new("RGB", (width, h + 60 * s), _BACKGROUND)
    draw = ImageDraw.Draw(img)
    colours = cell_colours(pattern.count)
    _draw_exploded(draw, pattern, colours, (0, 50 * s, panel, panel))
    half = panel // 2
    _draw_slice(
        draw, pattern, colours, 2, (panel, 50 * s, half, half), "slice z = 0 (impact plane)"
    )
    _draw_slice(
        draw, pattern, colours, 1, (panel + half, 50 * s, half, half), "slice y = 0 (depth)"
    )
    title = (
        f"{pattern.spec.kind} · {pattern.count} cells · seed {pattern.spec.seed} · "
        f"{pattern.spec.region.kind} · {pattern.id}"
    )
    draw.text((20 * s, 14 * s), title, fill=_INK, font=_font(22 * s))
    draw.text(
        (20 * s, h + 20 * s),
        "exploded view; +z (impact direction) points away",
        fill=(110, 110, 110),
        font=_font(16 * s),
    )
    vols = pattern.cells.volumes
    stats = [
        f"cells {pattern.count}   faces {len(pattern.cells.face_areas)}   "
        f"bonds {len(pattern.bonds[1])}",
        f"cell volume min {vols.min():.3g}  mean {vols.mean():.3g}  max {vols.max():.3g}",
        f"total {vols.sum():.10g} (region {pattern.spec.region.volume:.10g})",
    ]
    for k, line in enumerate(stats):
        draw.text(
            (panel + 30 * s, 50 * s + half + 40 * s + k * 30 * s),
            line,
            fill=_INK,
            font=_font(17 * s),
        )
    out = img.resize((width // s, (h + 60 * s) // s), Image.Resampling.LANCZOS)
    buf = io.BytesIO()
    out.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def _draw_exploded(
    draw: ImageDraw.ImageDraw,
    pattern: Pattern,
    colours: NDArray[np.float64],
    box: tuple[int, int, int, int],
) -> None:
    c = pattern.cells
    n = pattern.count
    explode = 0.18 + 0.25 / (1.0 + n / 200.0)
    view = _view_matrix()
    light = np.array([0.35, 0.55, 0.75])
    light /= np.linalg.norm(light)
    face_cell = np.repeat(np.arange(n), np.diff(c.cell_face_offsets))
    vert_cell = np.repeat(np.arange(n), np.diff(c.cell_vertex_offsets))
    moved = c.vertices + explode * c.centroids[vert_cell]
    screen = moved @ view.T
    normals_v = c.face_normals @ view.T
    visible = normals_v[:, 2] > 1e-9  # towards the viewer
    x0, y0, w, h = box
    extent = np.max(np.abs(screen[:, :2])) * 1.04 + 1e-12
    scale = 0.5 * min(w, h) / extent
    fo = c.face_vertex_offsets
    faces = np.flatnonzero(visible)
    depth = np.empty(len(faces))
    polys = []
    for k, f in enumerate(faces):
        idx = c.face_vertices[fo[f] : fo[f + 1]] + c.cell_vertex_offsets[face_cell[f]]
        pts = screen[idx]
        depth[k] = pts[:, 2].mean()
        polys.append(pts[:, :2])
    for k in np.argsort(depth, kind="stable"):
        f = faces[k]
        shade = 0.5 + 0.5 * max(0.0, float(normals_v[f] @ light))
        rgb = tuple(int(255 * min(1.0, v * shade)) for v in colours[face_cell[f]])
        edge = tuple(int(v * 0.55) for v in rgb)
        xy = [(x0 + w / 2 + px * scale, y0 + h / 2 - py * scale) for px, py in polys[k]]
        draw.polygon(xy, fill=rgb, outline=edge, width=max(1, _SUPERSAMPLE))


def _draw_slice(
    draw: ImageDraw.ImageDraw,
    pattern: Pattern,
    colours: NDArray[np.float64],
    axis: int,
    box: tuple[int, int, int, int],
    label: str,
) -> None:
    x0, y0, w, h = box
    pad = 30 * _SUPERSAMPLE
    scale = 0.5 * (min(w, h) - 2 * pad) / 1.0
    cx, cy = x0 + w / 2, y0 + h / 2 + pad / 2
    keep = [a for a in range(3) if a != axis]
    c = pattern.cells
    fo = c.face_vertex_offsets
    for i in range(pattern.count):
        v0, v1 = c.cell_vertex_offsets[i], c.cell_vertex_offsets[i + 1]
        verts = c.vertices[v0:v1]
        t = verts[:, axis]
        if t.min() >= 0.0 or t.max() <= 0.0:
            continue
        f0, f1 = c.cell_face_offsets[i], c.cell_face_offsets[i + 1]
        pts = []
        for f in range(f0, f1):
            ring = c.face_vertices[fo[f] : fo[f + 1]]
            a = ring
            b = np.roll(ring, -1)
            ta, tb = t[a], t[b]
            cross = (ta < 0) != (tb < 0)
            if np.any(cross):
                u = ta[cross] / (ta[cross] - tb[cross])
                p = verts[a[cross]] + u[:, None] * (verts[b[cross]] - verts[a[cross]])
                pts.append(p[:, keep])
        if not pts:
            continue
        poly = np.vstack(pts)
        centre = poly.mean(axis=0)
        ang = np.arctan2(poly[:, 1] - centre[1], poly[:, 0] - centre[0])
        poly = poly[np.argsort(ang)]
        rgb = tuple(int(255 * v) for v in colours[i])
        xy = [(cx + px * scale, cy - py * scale) for px, py in poly]
        if len(xy) >= 3:
            draw.polygon(xy, fill=rgb, outline=(60, 60, 60), width=max(1, _SUPERSAMPLE))
    names = "xyz"
    draw.text(
        (x0 + pad, y0 + 4 * _SUPERSAMPLE),
        f"{label}: {names[keep[0]]} to the right, {names[keep[1]]} up",
        fill=_INK,
        font=_font(15 * _SUPERSAMPLE),
    )
