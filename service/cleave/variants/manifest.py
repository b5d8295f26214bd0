"""A variant set on disk, for bundling with a game build: one GLB per variant and a
``manifest.json`` (sites, normals, IDs, fragment counts)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from cleave.errors import NotFoundError
from cleave.variants.build import VARIANTS_VERSION, VariantSet
from cleave_geometry.atomic import write_atomic

MANIFEST = "manifest.json"


def variant_file(index: int, variant_id: str) -> str:
    """File name of a variant's GLB inside a variant folder."""
    return f"variant-{index:03d}-{variant_id}.glb"


def write_variant_dir(vset: VariantSet, folder: Path) -> dict[str, Any]:
    """Write every GLB, then the manifest last (atomically); returns the manifest."""
    folder.mkdir(parents=True, exist_ok=True)
    manifest = vset.to_json()
    for row, variant in zip(manifest["variants"], vset.variants, strict=True):
        row["file"] = variant_file(variant.index, variant.id)
        write_atomic(folder / row["file"], variant.glb)
    text = json.dumps(manifest, indent=2, sort_keys=True, allow_nan=False) + "\n"
    write_atomic(folder / MANIFEST, text.encode())
    return manifest


def read_manifest(folder: Path) -> dict[str, Any]:
    """Read and check a variant folder's manifest."""
    path = Path(folder) / MANIFEST
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise NotFoundError(f"{folder}: no {MANIFEST} (not a variant folder)") from None
    except (OSError, ValueError) as exc:
        raise NotFoundError(f"{path}: unreadable variant manifest ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != "cleave.variants":
        raise NotFoundError(f"{path}: not a cleave variant manifest")
    if data.get("format_version") != VARIANTS_VERSION:
        raise NotFoundError(
            f"{path}: variant manifest version {data.get('format_version')!r} is not supported"
        )
    rows = data.get("variants")
    if not isinstance(rows, list) or not rows:
        raise NotFoundError(f"{path}: the manifest lists no variants")
    return data
