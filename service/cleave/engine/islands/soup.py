"""Islands out of a labelled triangle soup: closedness check, edge-connected components,
and the render attributes of every island's triangles."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from cleave.engine._manifold import Piece
from cleave.engine.attributes.assemble import attributes
from cleave.engine.islands._islands_kernel import soup_components, split
from cleave.engine.islands.merge import RawIsland
from cleave.engine.placement.cells import AlignedCells
from cleave.engine.source.surface import Source

FloatArray = NDArray[np.float64]


class SoupError(Exception):
    """The soup is not a set of closed, consistently oriented pieces."""


def islands_from_soup(
    lab: NDArray[np.int64],
    fid: NDArray[np.int64],
    from_mesh: NDArray[np.bool_],
    tk: NDArray[np.int64],
    kpos: FloatArray,
    source: Source,
    cells: AlignedCells,
    uv_scale: float,
) -> list[RawIsland]:
    """Split the labelled triangle soup into edge-connected closed islands (render
    attributes computed once, for the triangles already grouped by island)."""
    n_keys = len(kpos)
    tk = np.ascontiguousarray(tk, dtype=np.int64)
    lab = np.ascontiguousarray(lab, dtype=np.int64)
    fid = np.ascontiguousarray(fid, dtype=np.int64)
    adj = source.edge_adjacency()
    if adj is None:  # not a closed oriented 2-manifold: match every edge
        adj = np.zeros((0, 3), dtype=np.int32)
    status, comp, ncomp, whole = soup_components(
        tk,
        fid,
        from_mesh,
        lab,
        source.triangles_int64(),
        adj,
        n_keys,
    )
    if status == 1:
        raise SoupError("a fragment has an edge used twice in one direction")
    if status == 2:
        raise SoupError("a fragment is not closed (an edge without its twin)")
    out: list[RawIsland] = []
    order_c, dest, tstart, local, fid_s, fm_s, vpos, vstart, vols, means, boxes = split(
        tk, comp, int(ncomp), kpos, kpos.mean(axis=0), fid, from_mesh
    )
    # in soup order (the source is read nearly in order), written in island order
    uvs, nrm, mats, gen = attributes(source, cells, kpos, tk, fid, from_mesh, uv_scale, whole, dest)
    for ci in range(int(ncomp)):
        t0, t1 = int(tstart[ci]), int(tstart[ci + 1])
        piece = Piece(
            vpos[vstart[ci] : vstart[ci + 1]],
            local[t0:t1],
            fid_s[t0:t1],
            fm_s[t0:t1],
            float(vols[ci]),
        )
        sub = (uvs[t0:t1], nrm[t0:t1], mats[t0:t1], gen[t0:t1])
        out.append(RawIsland(int(lab[order_c[t0]]), piece, (), sub, means[ci], boxes[ci]))
    return out
