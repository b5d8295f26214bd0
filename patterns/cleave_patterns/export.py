"""Plain-JSON views of a pattern: a summary, and every cell for other tools."""

from __future__ import annotations

from typing import Any

import numpy as np

from cleave_patterns.format import FORMAT_VERSION
from cleave_patterns.pattern import Pattern


def summary(pattern: Pattern, nbytes: int | None = None) -> dict[str, Any]:
    """What ``cleave pattern info`` prints: identity, spec and a few statistics."""
    c = pattern.cells
    vols = c.volumes
    out: dict[str, Any] = {
        "id": pattern.id,
        "kind": pattern.spec.kind,
        "cells": pattern.count,
        "seed": pattern.spec.seed,
        "region": pattern.spec.region.to_json(),
        "params": pattern.spec.params,
        "volume_total": pattern.volume_total,
        "region_volume": pattern.spec.region.volume,
        "faces": len(c.face_areas),
        "bonds": len(pattern.bonds[1]),
        "cell_volume": {
            "min": float(vols.min()),
            "mean": float(vols.mean()),
            "max": float(vols.max()),
        },
        "format_version": FORMAT_VERSION,
        "generator_version": pattern.generator_version,
    }
    if nbytes is not None:
        out["bytes"] = nbytes
    return out


def cells_json(pattern: Pattern) -> dict[str, Any]:
    """Every cell as ``{"site", "vertices", "faces", "neighbors"}`` plus its planes,
    area, volume and centroid, under ``"cells"``; ``-1`` neighbours are the boundary.
    """
    cells = []
    for i in range(pattern.count):
        cell = pattern.cell(i)
        cells.append(
            {
                "site": cell.site.tolist(),
                "vertices": cell.vertices.tolist(),
                "faces": [f.tolist() for f in cell.faces],
                "neighbors": cell.neighbors.tolist(),
                "normals": cell.normals.tolist(),
                "offsets": cell.offsets.tolist(),
                "areas": cell.areas.tolist(),
                "volume": cell.volume,
                "centroid": cell.centroid.tolist(),
            }
        )
    pairs, areas = pattern.bonds
    return {
        "id": pattern.id,
        "kind": pattern.spec.kind,
        "region": pattern.spec.region.to_json(),
        "frame": "origin = impact point, +z = impact direction (into the object), half-size 1",
        "cells": cells,
        "bonds": [
            {"cells": [int(a), int(b)], "area": float(s)}
            for (a, b), s in zip(pairs.tolist(), np.asarray(areas).tolist(), strict=True)
        ],
    }
