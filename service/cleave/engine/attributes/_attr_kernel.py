"""Numba kernel: exterior render attributes interpolated from the source triangles."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def exterior(
    pos: np.ndarray,
    tri: np.ndarray,
    src: np.ndarray,
    from_mesh: np.ndarray,
    whole: np.ndarray,
    spos: np.ndarray,
    stri: np.ndarray,
    suv: np.ndarray,
    snrm: np.ndarray,
    sunit: np.ndarray,
    smat: np.ndarray,
    sgen: np.ndarray,
    uv_out: np.ndarray,
    nrm_out: np.ndarray,
    mat_out: np.ndarray,
    gen_out: np.ndarray,
    dest: np.ndarray,
    r0: int,
    r1: int,
) -> Any:
    """Render attributes of the ``from_mesh`` rows ``r`` in ``[r0, r1)`` (source triangle
    ``src[r]``), written to output row ``dest[r]``: copied when ``whole[r]`` (the source
    triangle itself: ``sunit`` holds its unit corner normals), else interpolated; its
    material and generated flag. (Rows in source order read the source nearly in order:
    faster than gathering them in output order.)"""
    for r in range(r0, r1):
        if not from_mesh[r]:
            continue
        s = src[r]
        d = dest[r]
        mat_out[d] = smat[s]
        gen_out[d] = sgen[s]
        if whole[r]:
            for k in range(3):
                uv_out[d, k, 0] = suv[s, k, 0]
                uv_out[d, k, 1] = suv[s, k, 1]
                nrm_out[d, k, 0] = sunit[s, k, 0]
                nrm_out[d, k, 1] = sunit[s, k, 1]
                nrm_out[d, k, 2] = sunit[s, k, 2]
        else:
            _interpolate_row(pos, tri, r, d, s, spos, stri, suv, snrm, uv_out, nrm_out)
    return None


@nb.njit(cache=True, inline="always")
def _interpolate_row(
    pos: np.ndarray,
    tri: np.ndarray,
    r: int,
    d: int,
    s: int,
    spos: np.ndarray,
    stri: np.ndarray,
    suv: np.ndarray,
    snrm: np.ndarray,
    uv_out: np.ndarray,
    nrm_out: np.ndarray,
) -> None:
    """Barycentric UVs and unit normals of row ``r``'s corners in source triangle ``s``,
    written to output row ``d``."""
    a0 = spos[stri[s, 0], 0]
    a1 = spos[stri[s, 0], 1]
    a2 = spos[stri[s, 0], 2]
    v00 = spos[stri[s, 1], 0] - a0
    v01 = spos[stri[s, 1], 1] - a1
    v02 = spos[stri[s, 1], 2] - a2
    v10 = spos[stri[s, 2], 0] - a0
    v11 = spos[stri[s, 2], 1] - a1
    v12 = spos[stri[s, 2], 2] - a2
    d00 = v00 * v00 + v01 * v01 + v02 * v02
    d01 = v00 * v10 + v01 * v11 + v02 * v12
    d11 = v10 * v10 + v11 * v11 + v12 * v12
    den = d00 * d11 - d01 * d01
    if den == 0.0:
        den = 1.0
    for k in range(3):
        q = tri[r, k]
        w0 = pos[q, 0] - a0
        w1 = pos[q, 1] - a1
        w2 = pos[q, 2] - a2
        d20 = w0 * v00 + w1 * v01 + w2 * v02
        d21 = w0 * v10 + w1 * v11 + w2 * v12
        bv = (d11 * d20 - d01 * d21) / den
        bw = (d00 * d21 - d01 * d20) / den
        bu = 1.0 - bv - bw
        for j in range(2):
            uv_out[d, k, j] = bu * suv[s, 0, j] + bv * suv[s, 1, j] + bw * suv[s, 2, j]
        n0 = bu * snrm[s, 0, 0] + bv * snrm[s, 1, 0] + bw * snrm[s, 2, 0]
        n1 = bu * snrm[s, 0, 1] + bv * snrm[s, 1, 1] + bw * snrm[s, 2, 1]
        n2 = bu * snrm[s, 0, 2] + bv * snrm[s, 1, 2] + bw * snrm[s, 2, 2]
        ln = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        if ln > 0.0:
            n0 /= ln
            n1 /= ln
            n2 /= ln
        nrm_out[d, k, 0] = n0
        nrm_out[d, k, 1] = n1
        nrm_out[d, k, 2] = n2


@nb.njit(cache=True, nogil=True)
def interior(
    pos: np.ndarray,
    tri: np.ndarray,
    code: np.ndarray,
    from_mesh: np.ndarray,
    face_normals: np.ndarray,
    region_normals: np.ndarray,
    scale: float,
    material: int,
    uv_out: np.ndarray,
    nrm_out: np.ndarray,
    mat_out: np.ndarray,
    gen_out: np.ndarray,
    dest: np.ndarray,
    r0: int,
    r1: int,
) -> Any:
    """Render attributes of the cut rows ``r`` in ``[r0, r1)`` (not ``from_mesh``),
    written to output row ``dest[r]``: the flat normal of its cutter plane (``code[r]``:
    a face row, or the number of faces plus a region plane), oriented like the triangle;
    UVs projected on that plane (the tangents of ``uv.plane_basis``), ``scale`` mesh
    units per UV unit; the interior ``material``."""
    n_faces = face_normals.shape[0]
    for r in range(r0, r1):
        if from_mesh[r]:
            continue
        c = code[r]
        if c < n_faces:
            n0, n1, n2 = face_normals[c, 0], face_normals[c, 1], face_normals[c, 2]
        else:
            k = c - n_faces
            n0, n1, n2 = region_normals[k, 0], region_normals[k, 1], region_normals[k, 2]
        i0, i1, i2 = tri[r, 0], tri[r, 1], tri[r, 2]
        a0, a1, a2 = pos[i1, 0] - pos[i0, 0], pos[i1, 1] - pos[i0, 1], pos[i1, 2] - pos[i0, 2]
        b0, b1, b2 = pos[i2, 0] - pos[i0, 0], pos[i2, 1] - pos[i0, 1], pos[i2, 2] - pos[i0, 2]
        g0 = a1 * b2 - a2 * b1
        g1 = a2 * b0 - a0 * b2
        g2 = a0 * b1 - a1 * b0
        sign = -1.0 if g0 * n0 + g1 * n1 + g2 * n2 < 0 else 1.0
        u0, u1, u2, v0, v1, v2 = tangent_basis(n0, n1, n2)
        d = dest[r]
        mat_out[d] = material
        gen_out[d] = True
        for k in range(3):
            q = tri[r, k]
            x, y, z = pos[q, 0], pos[q, 1], pos[q, 2]
            uv_out[d, k, 0] = (x * u0 + y * u1 + z * u2) / scale
            uv_out[d, k, 1] = (x * v0 + y * v1 + z * v2) / scale
            nrm_out[d, k, 0] = n0 * sign
            nrm_out[d, k, 1] = n1 * sign
            nrm_out[d, k, 2] = n2 * sign
    return None


@nb.njit(cache=True, inline="always")
def tangent_basis(n0: float, n1: float, n2: float) -> tuple[float, ...]:
    """:func:`cleave.engine.attributes.uv.plane_basis` of one unit normal, compiled: ``(u, v)`` with
    ``u = n × e`` (``e`` the axis of ``n``'s smallest component) made unit, ``v = n × u``."""
    m0, m1, m2 = abs(n0), abs(n1), abs(n2)
    e0, e1, e2 = 0.0, 0.0, 0.0
    if m0 <= m1 and m0 <= m2:
        e0 = 1.0
    elif m1 <= m2:
        e1 = 1.0
    else:
        e2 = 1.0
    u0 = n1 * e2 - n2 * e1
    u1 = n2 * e0 - n0 * e2
    u2 = n0 * e1 - n1 * e0
    lu = max(np.sqrt(u0 * u0 + u1 * u1 + u2 * u2), 1e-300)
    u0, u1, u2 = u0 / lu, u1 / lu, u2 / lu
    return u0, u1, u2, n1 * u2 - n2 * u1, n2 * u0 - n0 * u2, n0 * u1 - n1 * u0
