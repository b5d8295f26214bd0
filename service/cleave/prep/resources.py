"""Companion files of a mesh file — an OBJ's material libraries and texture images, a
text glTF's buffers and images — from the folder beside it (the CLI) or from a ``.zip``
upload holding the mesh and its files (the HTTP API). Reads are bounded: every size is
checked before the bytes are read or inflated.
"""

from __future__ import annotations

import hashlib
import io
import posixpath
import zipfile
from dataclasses import dataclass
from pathlib import Path

from cleave.errors import MeshFormatError, MeshLimitError
from cleave.prep.limits import Limits

#: Mesh file extensions a bundle's main file may have.
MESH_EXTENSIONS = ("obj", "glb", "gltf", "stl", "ply")
#: Most entries a .zip upload may hold.
MAX_BUNDLE_ENTRIES = 1000


class Resources:
    """Named companion files read on demand, within a byte budget; remembers the SHA-256
    of every file read (so that a mesh ID can depend on them)."""

    def __init__(self, budget: int) -> None:
        self.budget = budget
        self.read_files: dict[str, str] = {}
        self._cache: dict[str, bytes | None] = {}

    def read(self, name: str) -> bytes | None:
        """The bytes of the file ``name`` (relative, ``/`` or ``\\`` separated), ``None``
        when there is no such file (or it lies outside the folder)."""
        key = normalise(name)
        if key is None:
            return None
        if key not in self._cache:
            data = self._fetch(key)
            if data is not None:
                self.read_files[key] = hashlib.sha256(data).hexdigest()
            self._cache[key] = data
        return self._cache[key]

    def _take(self, size: int, key: str) -> None:
        """Charge ``size`` bytes of ``key`` to the budget (refused when over)."""
        if size > self.budget:
            raise MeshLimitError(
                f"the mesh's companion file '{key}' is {size} bytes, over the remaining "
                f"limit of {self.budget} bytes"
            )
        self.budget -= size

    def _fetch(self, key: str) -> bytes | None:
        raise NotImplementedError


class FolderResources(Resources):
    """Files in a folder (and its sub-folders): the folder of a mesh file on disk."""

    def __init__(self, root: str | Path, limits: Limits | None = None) -> None:
        super().__init__((limits or Limits()).max_file_bytes)
        self.root = Path(root).resolve()

    def _fetch(self, key: str) -> bytes | None:
        path = (self.root / key).resolve()
        if not path.is_relative_to(self.root) or not path.is_file():
            return None
        self._take(path.stat().st_size, key)
        return path.read_bytes()


class BundleResources(Resources):
    """Members of a zip archive, named relative to the folder of its mesh file (matched
    exactly, else case-insensitively when that is unambiguous)."""

    def __init__(self, archive: zipfile.ZipFile, folder: str, budget: int) -> None:
        super().__init__(budget)
        self.archive = archive
        self.folder = folder
        self.members = {i.filename: i for i in archive.infolist() if not i.is_dir()}
        lower: dict[str, list[str]] = {}
        for member in self.members:
            lower.setdefault(member.lower(), []).append(member)
        self.lower = {k: v[0] for k, v in lower.items() if len(v) == 1}

    def _fetch(self, key: str) -> bytes | None:
        full = posixpath.join(self.folder, key) if self.folder else key
        member = full if full in self.members else self.lower.get(full.lower())
        if member is None:
            return None
        return read_member(self.archive, self.members[member], self)


@dataclass(frozen=True, eq=False)
class Bundle:
    """A .zip upload opened: its mesh file (name and bytes) and the other files."""

    name: str
    data: bytes
    resources: BundleResources


def open_bundle(data: bytes, limits: Limits) -> Bundle:
    """The mesh file of a .zip upload and its companion files.

    The archive must hold exactly one mesh file (OBJ, GLB, glTF, STL or PLY); the sum of
    the declared sizes of all members is checked against the file-size limit before
    anything is inflated, and each member is read with that cap, so a member that
    inflates to more than it declares is refused as well.
    """
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        infos = [i for i in archive.infolist() if not i.is_dir()]
    except (zipfile.BadZipFile, ValueError, EOFError, OSError) as exc:
        raise MeshFormatError(f"malformed .zip upload: {exc}") from None
    if len(infos) > MAX_BUNDLE_ENTRIES:
        raise MeshLimitError(
            f".zip upload has {len(infos)} files, over the limit of {MAX_BUNDLE_ENTRIES}"
        )
    declared = sum(i.file_size for i in infos)
    if declared > limits.max_file_bytes:
        raise MeshLimitError(
            f".zip upload inflates to {declared} bytes, over the limit of "
            f"{limits.max_file_bytes} bytes"
        )
    meshes = [i for i in infos if _is_mesh(i.filename)]
    if len(meshes) != 1:
        found = ", ".join(sorted(i.filename for i in meshes)[:5]) or "none"
        raise MeshFormatError(
            f".zip upload must hold exactly one mesh file (OBJ, GLB, glTF, STL, PLY); found {found}"
        )
    resources = BundleResources(archive, posixpath.dirname(meshes[0].filename), declared)
    main = read_member(archive, meshes[0], resources)
    return Bundle(posixpath.basename(meshes[0].filename), main, resources)


def read_member(archive: zipfile.ZipFile, info: zipfile.ZipInfo, resources: Resources) -> bytes:
    """One member of ``archive``, its declared size charged to ``resources``' budget and
    enforced while inflating."""
    resources._take(info.file_size, info.filename)
    if info.flag_bits & 0x1:
        raise MeshFormatError(f".zip member '{info.filename}' is encrypted")
    try:
        with archive.open(info) as fh:
            data = fh.read(info.file_size + 1)
    except (zipfile.BadZipFile, NotImplementedError, ValueError, EOFError, OSError) as exc:
        raise MeshFormatError(f".zip member '{info.filename}' is unreadable: {exc}") from None
    if len(data) != info.file_size:
        raise MeshFormatError(f".zip member '{info.filename}' is not the size it declares")
    return data


def normalise(name: str) -> str | None:
    """A companion file's name as a clean relative POSIX path, ``None`` for an absolute
    path or one that leaves the folder."""
    text = name.strip().replace("\\", "/")
    if not text or text.startswith("/") or (len(text) > 1 and text[1] == ":"):
        return None
    clean = posixpath.normpath(text)
    if clean == ".." or clean.startswith("../") or clean == ".":
        return None
    return clean


def _is_mesh(name: str) -> bool:
    base = posixpath.basename(name)
    if name.startswith("__MACOSX/") or base.startswith("."):
        return False
    return base.rsplit(".", 1)[-1].lower() in MESH_EXTENSIONS if "." in base else False
