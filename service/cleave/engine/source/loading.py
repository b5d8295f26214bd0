"""Inputs of a fracture from names and files: patterns (file, built-in name or ID) and
meshes (a prepared artifact, or a raw mesh prepared on the fly)."""

from __future__ import annotations

from pathlib import Path

import cleave_patterns
from cleave.errors import NotFoundError
from cleave.prep.model import PreparedMesh
from cleave_patterns import Pattern


def resolve_pattern(spec: str) -> Pattern:
    """A pattern from a file path, a built-in name, or the ID of a built-in."""
    path = Path(spec)
    if path.is_file():
        return cleave_patterns.load(path)
    names = [b.name for b in cleave_patterns.BUILTINS]
    if spec in names:
        return cleave_patterns.build(spec)
    if cleave_patterns.is_pattern_id(spec):
        for name in names:
            pat = cleave_patterns.build(name)
            if pat.id == spec:
                return pat
        raise NotFoundError(f"no built-in pattern has ID {spec}")
    raise NotFoundError(
        f"pattern {spec!r} is neither a file, a built-in name ({', '.join(names)}) nor an ID"
    )


def load_prepared(path: str | Path) -> PreparedMesh:
    """A prepared mesh from an artifact file, or from a raw mesh file prepared now (its
    materials' files — MTL, textures, glTF buffers — read from beside it)."""
    from cleave.prep import from_bytes, is_artifact, prepare_mesh
    from cleave.prep.resources import FolderResources

    p = Path(path)
    data = p.read_bytes()
    if is_artifact(data):
        return from_bytes(data)
    return prepare_mesh(data, p.name, resources=FolderResources(p.parent))
