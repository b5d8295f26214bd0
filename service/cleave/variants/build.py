"""Build a variant set: fracture a prepared mesh once per impact site."""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cleave.engine import FractureOptions, FractureRequest, fracture
from cleave.errors import FractureError
from cleave.prep.model import PreparedMesh
from cleave.variants.sites import surface_sites
from cleave_geometry.canonical import canonical_json
from cleave_patterns import Pattern

FloatArray = NDArray[np.float64]

#: Version of the variant-set recipe (site sampling + manifest); part of every set ID.
VARIANTS_VERSION = 1
MAX_VARIANTS = 256


@dataclass(frozen=True, eq=False)
class Variant:
    """One pre-fractured version: where it was hit, and its fragments as a GLB."""

    index: int
    id: str
    site: FloatArray
    normal: FloatArray  # inward unit normal = impact direction
    fragments: int
    triangles: int
    glb: bytes

    def to_json(self) -> dict[str, Any]:
        """Manifest entry (without the GLB bytes)."""
        return {
            "index": self.index,
            "id": self.id,
            "site": [float(x) for x in self.site],
            "normal": [float(x) for x in self.normal],
            "fragments": self.fragments,
            "triangles": self.triangles,
            "bytes": len(self.glb),
        }


@dataclass(frozen=True, eq=False)
class VariantSet:
    """K variants of one mesh with one pattern; ``id`` hashes the recipe and results."""

    id: str
    mesh_id: str
    pattern_id: str
    seed: int
    radius: float | None
    scale: float | None
    options: dict[str, Any]
    variants: tuple[Variant, ...]

    @property
    def sites(self) -> FloatArray:
        """(K, 3) impact sites."""
        return np.array([v.site for v in self.variants])

    def to_json(self) -> dict[str, Any]:
        """The manifest: sites, normals, IDs, fragment counts."""
        return {
            "format": "cleave.variants",
            "format_version": VARIANTS_VERSION,
            "id": self.id,
            "mesh_id": self.mesh_id,
            "pattern_id": self.pattern_id,
            "seed": self.seed,
            "radius": self.radius,
            "scale": self.scale,
            "options": self.options,
            "count": len(self.variants),
            "variants": [v.to_json() for v in self.variants],
        }


def variant_id(glb: bytes) -> str:
    """Content ID of a variant: ``var_`` + hex digest of its GLB."""
    return "var_" + hashlib.sha256(glb).hexdigest()[:32]


def build_variants(
    prepared: PreparedMesh,
    pattern: Pattern,
    count: int,
    seed: int = 0,
    radius: float | None = None,
    scale: float | None = None,
    options: FractureOptions | None = None,
    progress: Callable[[float], None] | None = None,
) -> VariantSet:
    """Fracture ``prepared`` at ``count`` sites spread over its surface (inward normal as
    the direction); deterministic for the same inputs."""
    if not 1 <= count <= MAX_VARIANTS:
        raise FractureError(f"variant count must be between 1 and {MAX_VARIANTS}, got {count}")
    opts = options or FractureOptions()
    sites, normals = surface_sites(prepared.surface, count, seed)
    variants = []
    for k in range(count):
        result = fracture(
            prepared, pattern, FractureRequest(sites[k], normals[k], radius, scale, seed, opts)
        )
        glb = result.to_glb()
        tri = sum(f.mesh.triangle_count for f in result.fragments)
        variants.append(
            Variant(k, variant_id(glb), sites[k], normals[k], len(result.fragments), tri, glb)
        )
        if progress is not None:
            progress((k + 1) / count)
    recipe = {
        "v": VARIANTS_VERSION,
        "mesh": prepared.id,
        "pattern": pattern.id,
        "seed": seed,
        "radius": radius,
        "scale": scale,
        "count": count,
        "options": opts.to_json(),
    }
    # Spaced separators: the form variant-set IDs were defined with (compact would
    # change every vset_ ID).
    digest = hashlib.sha256(canonical_json(recipe, spaced=True))
    for v in variants:
        digest.update(v.id.encode())
    return VariantSet(
        id="vset_" + digest.hexdigest()[:32],
        mesh_id=prepared.id,
        pattern_id=pattern.id,
        seed=seed,
        radius=radius,
        scale=scale,
        options=opts.to_json(),
        variants=tuple(variants),
    )
