"""Materials of the GLB: each material's glTF metallic-roughness description with its
textures, samplers and images (the source's PNG / JPEG bytes in buffer views of the
binary chunk), texture coordinates in glTF's convention, and tangents for normal maps.

The writer (:mod:`cleave.engine.output.glb`) calls :func:`flip_v` and :func:`tangents` per node
and :func:`add_materials` once. Output is byte-deterministic: textures, samplers and
images are numbered by first use in material order.

Texture coordinates: meshes keep UVs as OBJ and trimesh do (origin at the image's lower
left); glTF puts the origin at the upper left, so the GLB stores ``(u, 1 - v)``.

Tangents: glTF viewers compute MikkTSpace tangents when a normal-mapped primitive has none,
from the primitive as it is. On a cut fragment that would differ from the intact mesh
along every cut (the averaging neighbourhood changes), so primitives whose material has a
normal texture get a ``TANGENT`` attribute instead: per render vertex, the area-weighted
sum of its triangles' ``dP/du`` made orthogonal to the vertex normal, with ``w`` the sign
of the ``dP/dv`` side (``v`` up the image, as normal maps are authored). A fragment's
exterior triangles lie inside source triangles with the same UV mapping, so their
``dP/du`` is the source's exactly; only vertices the cut adds average over fewer
triangles than the intact mesh's (docs/materials.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from cleave.prep.materials import (
    DEFAULT_EXTERIOR,
    DEFAULT_INTERIOR,
    Image,
    Material,
    MaterialSet,
    Sampler,
    Texture,
)

_TRANSFORM = "KHR_texture_transform"


class Chunk(Protocol):
    """The GLB writer's binary chunk: blocks of bytes and their buffer views."""

    views: list[dict[str, Any]]

    def block(self, data: NDArray[np.uint8]) -> int: ...


def flip_v(blob: NDArray[np.uint8], count: int) -> None:
    """Turn the UVs of a rendered node (``count`` vertices; see
    :func:`cleave.engine.output._dedupe_kernel.render_vertices`) into glTF's ``(u, 1 - v)``."""
    uv = blob[24 * count : 32 * count].view(np.float32).reshape(-1, 2)
    uv[:, 1] = np.float32(1.0) - uv[:, 1]


def normal_mapped(material_set: MaterialSet | None, sizes: Sequence[int]) -> list[bool]:
    """Per material, whether it has triangles here and a normal texture."""
    if material_set is None:
        return [False] * len(sizes)
    out = []
    for m, size in enumerate(sizes):
        mat = material_set.get(m)
        out.append(bool(size) and mat is not None and mat.has_normal_map)
    return out


def tangents(blob: NDArray[np.uint8], count: int) -> NDArray[np.uint8]:
    """The ``TANGENT`` block (``count`` float32 XYZW) of a rendered node, before
    :func:`flip_v`: see the module docstring."""
    f = blob[: 32 * count].view(np.float32)
    pos = f[: 3 * count].reshape(-1, 3).astype(np.float64)
    nrm = f[3 * count : 6 * count].reshape(-1, 3).astype(np.float64)
    uv = f[6 * count :].reshape(-1, 2).astype(np.float64)
    tri = blob[32 * count :].view(np.uint32).reshape(-1, 3).astype(np.int64)
    e1 = pos[tri[:, 1]] - pos[tri[:, 0]]
    e2 = pos[tri[:, 2]] - pos[tri[:, 0]]
    d1 = uv[tri[:, 1]] - uv[tri[:, 0]]
    d2 = uv[tri[:, 2]] - uv[tri[:, 0]]
    r = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    sign = np.sign(r)[:, None]  # area weighting: dP/du and dP/dv scaled by |r|
    sdir = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * sign
    tdir = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * sign
    corner = tri.reshape(-1)
    acc_t = _sum_at(corner, np.repeat(sdir, 3, axis=0), count)
    acc_b = _sum_at(corner, np.repeat(tdir, 3, axis=0), count)
    t = acc_t - nrm * np.einsum("ij,ij->i", nrm, acc_t)[:, None]
    length = np.linalg.norm(t, axis=1)
    weak = ~(length > 1e-12 * np.maximum(np.linalg.norm(acc_t, axis=1), 1e-300))
    t[weak] = _perpendicular(nrm[weak])
    t /= np.linalg.norm(t, axis=1)[:, None]
    w = np.where(np.einsum("ij,ij->i", np.cross(nrm, t), acc_b) < 0, -1.0, 1.0)
    out = np.concatenate([t, w[:, None]], axis=1).astype(np.float32)
    return out.reshape(-1).view(np.uint8)


def _sum_at(index: NDArray[np.int64], rows: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """``out[i] = sum of rows[j] where index[j] == i`` (``count`` rows, in order)."""
    cols = [np.bincount(index, weights=rows[:, c], minlength=count) for c in range(3)]
    out: NDArray[np.float64] = np.stack(cols, axis=1)
    return out


def _perpendicular(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to each unit row of ``n`` (any, deterministic)."""
    axis = np.zeros_like(n)
    axis[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    p: NDArray[np.float64] = np.cross(n, axis)
    out: NDArray[np.float64] = p / np.maximum(np.linalg.norm(p, axis=1), 1e-300)[:, None]
    return out


def add_materials(
    doc: dict[str, Any],
    chunk: Chunk,
    material_names: Sequence[str],
    interior: int,
    material_set: MaterialSet | None,
) -> None:
    """Set ``doc["materials"]`` (and ``textures``, ``samplers``, ``images``, used
    extensions), the images' bytes appended to ``chunk`` as buffer views."""
    out = _Textures(chunk)
    mats = []
    for i, name in enumerate(material_names):
        described = None if material_set is None else material_set.get(i)
        if described is None:
            base = DEFAULT_INTERIOR if i == interior else DEFAULT_EXTERIOR
            mats.append(material_json(base, name, out))
        else:
            mats.append(material_json(described, described.name, out))
    doc["materials"] = mats
    for key, items in (("textures", out.textures), ("samplers", out.samplers)):
        if items:
            doc[key] = items
    if out.images:
        doc["images"] = out.images
    if out.extensions:
        doc["extensionsUsed"] = sorted({*doc.get("extensionsUsed", []), *out.extensions})


def material_json(m: Material, name: str, out: _Textures) -> dict[str, Any]:
    """The glTF ``materials[]`` entry of ``m`` named ``name`` (glTF defaults omitted,
    except the three factors every Cleave material states)."""
    pbr: dict[str, Any] = {
        "baseColorFactor": list(m.base_color),
        "metallicFactor": m.metallic,
        "roughnessFactor": m.roughness,
    }
    if m.base_color_texture is not None:
        pbr["baseColorTexture"] = out.info(m.base_color_texture)
    if m.metallic_roughness_texture is not None:
        pbr["metallicRoughnessTexture"] = out.info(m.metallic_roughness_texture)
    doc: dict[str, Any] = {"name": name, "pbrMetallicRoughness": pbr}
    if m.normal_texture is not None:
        doc["normalTexture"] = out.info(m.normal_texture)
        if m.normal_scale != 1.0:
            doc["normalTexture"]["scale"] = m.normal_scale
    if m.occlusion_texture is not None:
        doc["occlusionTexture"] = out.info(m.occlusion_texture)
        if m.occlusion_strength != 1.0:
            doc["occlusionTexture"]["strength"] = m.occlusion_strength
    if any(m.emissive):
        doc["emissiveFactor"] = list(m.emissive)
    if m.emissive_texture is not None:
        doc["emissiveTexture"] = out.info(m.emissive_texture)
    if m.alpha_mode != "OPAQUE":
        doc["alphaMode"] = m.alpha_mode
        if m.alpha_mode == "MASK":
            doc["alphaCutoff"] = m.alpha_cutoff
    if m.double_sided:
        doc["doubleSided"] = True
    return doc


class _Textures:
    """The document's textures, samplers and images, each added once."""

    def __init__(self, chunk: Chunk) -> None:
        self.chunk = chunk
        self.textures: list[dict[str, int]] = []
        self.samplers: list[dict[str, int]] = []
        self.images: list[dict[str, Any]] = []
        self.extensions: set[str] = set()
        self._texture: dict[tuple[str, Sampler], int] = {}
        self._sampler: dict[Sampler, int] = {}
        self._image: dict[str, int] = {}

    def info(self, tex: Texture) -> dict[str, Any]:
        """The ``textureInfo`` of ``tex``."""
        key = (tex.image.sha256, tex.sampler)
        if key not in self._texture:
            self._texture[key] = len(self.textures)
            self.textures.append(
                {
                    "sampler": self._sampler_index(tex.sampler),
                    "source": self._image_index(tex.image),
                }
            )
        out: dict[str, Any] = {"index": self._texture[key]}
        if tex.tex_coord:
            out["texCoord"] = tex.tex_coord
        if tex.transform is not None:
            ou, ov, rot, su, sv = tex.transform
            ext: dict[str, Any] = {}
            if ou or ov:
                ext["offset"] = [ou, ov]
            if rot:
                ext["rotation"] = rot
            if su != 1.0 or sv != 1.0:
                ext["scale"] = [su, sv]
            out["extensions"] = {_TRANSFORM: ext}
            self.extensions.add(_TRANSFORM)
        return out

    def _sampler_index(self, sampler: Sampler) -> int:
        if sampler not in self._sampler:
            self._sampler[sampler] = len(self.samplers)
            self.samplers.append(sampler.to_gltf())
        return self._sampler[sampler]

    def _image_index(self, image: Image) -> int:
        if image.sha256 not in self._image:
            data = np.frombuffer(image.data + b"\0" * (-len(image.data) % 4), dtype=np.uint8)
            at = self.chunk.block(data)
            self.chunk.views.append({"buffer": 0, "byteOffset": at, "byteLength": len(image.data)})
            self._image[image.sha256] = len(self.images)
            self.images.append(
                {"bufferView": len(self.chunk.views) - 1, "mimeType": image.mime_type}
            )
        return self._image[image.sha256]
