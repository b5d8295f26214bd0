"""Material descriptions of a source file as :mod:`cleave.prep.materials` models: OBJ
material libraries (MTL) and glTF materials, with their texture images.

The importer (:mod:`cleave.prep.load`) lets trimesh read the geometry and asks this module
what each part's material is: a :class:`Catalogue` maps the material name trimesh gives a
part to the output name and description. glTF materials are renamed to unique tags for
trimesh (and their images withheld from it, so nothing is decoded twice); OBJ parts are
named by their ``usemtl`` statement.

MTL statements (see docs/materials.md): ``Kd`` base colour, ``d`` / ``Tr``
alpha (blended when below 1), ``map_Kd`` base-colour texture, ``Ke`` / ``map_Ke`` emissive,
``norm`` / ``map_Bump`` / ``bump`` normal texture (``-bm`` its scale), ``Pm`` / ``Pr``
metallic and roughness factors (else roughness from ``Ns`` as Blender writes it), texture
options ``-clamp on`` (clamp to edge), ``-o`` / ``-s`` (a texture transform). Other maps
are listed in the notes as not kept.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import struct
from dataclasses import dataclass, field
from typing import Any
from urllib.parse import unquote

from cleave.errors import MeshFormatError
from cleave.prep.materials import (
    CLAMP_TO_EDGE,
    INTERIOR_NAME,
    REPEAT,
    Image,
    Material,
    Sampler,
    Texture,
    read_image,
)
from cleave.prep.resources import Resources

#: Prefix of the names glTF materials carry while trimesh parses the file.
TAG = "__cleave_material_"

_GLB_MAGIC = 0x46546C67
_JSON, _BIN = 0x4E4F534A, 0x004E4942


@dataclass
class Catalogue:
    """What is known of a file's materials, by the material name trimesh gives a part:
    ``named[key] = (output name, description)``; ``interior`` is the file's material named
    :data:`~cleave.prep.materials.INTERIOR_NAME` (the mesh's cut-face material) if any;
    ``notes`` says what could not be kept."""

    named: dict[str, tuple[str, Material | None]] = field(default_factory=dict)
    interior: Material | None = None
    notes: list[str] = field(default_factory=list)

    def resolve(self, key: str) -> tuple[str, Material | None]:
        """The output name and description of the part material ``key``."""
        return self.named.get(key, (key, None))


# --------------------------------------------------------------------------- OBJ / MTL


def obj_catalogue(libraries: list[str], used: list[str], resources: Resources | None) -> Catalogue:
    """The materials of an OBJ whose ``mtllib`` statements name ``libraries`` and whose
    ``usemtl`` statements name ``used``. Without ``resources`` (a lone uploaded file) the
    materials stay undescribed, as no library can be read."""
    cat = Catalogue()
    if resources is None:
        return cat
    statements: dict[str, dict[str, str]] = {}
    for lib in libraries:
        data = resources.read(lib)
        if data is None:
            cat.notes.append(f"material library '{lib}' not found: its materials are flat")
            continue
        statements.update(parse_mtl(data))
    images = _ImageReader(resources, cat.notes)
    for name in used:
        st = statements.get(name)
        if st is None:
            if libraries:
                cat.notes.append(f"material '{name}' is not in the material libraries: flat")
            continue
        cat.named[name] = (name, mtl_material(name, st, images))
    if INTERIOR_NAME in cat.named:
        cat.interior = cat.named[INTERIOR_NAME][1]
    elif INTERIOR_NAME in statements:
        cat.interior = mtl_material(INTERIOR_NAME, statements[INTERIOR_NAME], images)
    return cat


def parse_mtl(data: bytes) -> dict[str, dict[str, str]]:
    """``{material: {keyword (lower case): rest of the line}}`` of an MTL file (statements
    before the first ``newmtl`` belong to no material and are ignored)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    out: dict[str, dict[str, str]] = {}
    current: dict[str, str] | None = None
    for raw in text.splitlines():
        parts = raw.strip().split(None, 1)
        if not parts or parts[0].startswith("#"):
            continue
        key, rest = parts[0].lower(), (parts[1] if len(parts) > 1 else "")
        if key == "newmtl":
            current = out[rest.strip()] = {}
        elif current is not None:
            current[key] = rest.strip()
    return out


#: Texture statement options and how many values each takes (``-o``/``-s``/``-t``: 1-3).
_OPTION_ARGS = {
    "-blendu": 1,
    "-blendv": 1,
    "-boost": 1,
    "-mm": 2,
    "-texres": 1,
    "-clamp": 1,
    "-bm": 1,
    "-imfchan": 1,
    "-type": 1,
    "-cc": 1,
}
_NOT_KEPT = ("map_ks", "map_ns", "map_d", "map_pr", "map_pm", "map_ka", "disp", "decal", "refl")


def mtl_material(name: str, st: dict[str, str], images: _ImageReader) -> Material:
    """The glTF description of MTL material ``name`` from its statements ``st``."""

    def texture(key: str) -> tuple[Texture | None, dict[str, list[float]]]:
        if key not in st:
            return None, {}
        filename, options = _texture_statement(st[key], name, key)
        image = images.read(filename, f"texture '{filename}' of material '{name}'")
        if image is None:
            return None, options
        return Texture(image, _mtl_sampler(options), 0, _mtl_transform(options)), options

    numbers = _Numbers(name)
    base_tex, _ = texture("map_kd")
    kd = numbers.colour(st, "kd", (1.0, 1.0, 1.0) if base_tex else (0.8, 0.8, 0.8))
    alpha = numbers.scalar(st, "d", None)
    if alpha is None:
        tr = numbers.scalar(st, "tr", None)
        alpha = 1.0 if tr is None else 1.0 - tr
    alpha = min(1.0, max(0.0, alpha))
    emissive_tex, _ = texture("map_ke")
    ke = numbers.colour(st, "ke", (1.0, 1.0, 1.0) if emissive_tex else (0.0, 0.0, 0.0))
    normal_key = next((k for k in ("norm", "map_bump", "bump") if k in st), None)
    normal_tex, normal_opts = texture(normal_key) if normal_key else (None, {})
    ns = numbers.scalar(st, "ns", None)
    roughness = numbers.scalar(st, "pr", None)
    if roughness is None:
        roughness = 0.9 if ns is None else 1.0 - math.sqrt(min(max(ns, 0.0), 1000.0) / 1000.0)
    for key in _NOT_KEPT:
        if key in st:
            images.notes.append(f"material '{name}': '{key}' has no glTF equivalent; not kept")
    return Material(
        name=name,
        base_color=(*kd, alpha),
        base_color_texture=base_tex,
        metallic=_clamp01(numbers.scalar(st, "pm", 0.0)),
        roughness=_clamp01(roughness),
        normal_texture=normal_tex,
        normal_scale=normal_opts.get("-bm", [1.0])[0],
        emissive=ke,
        emissive_texture=emissive_tex,
        alpha_mode="BLEND" if alpha < 1.0 else "OPAQUE",
    )


_KEYWORDS = {"kd": "Kd", "ke": "Ke", "ns": "Ns", "tr": "Tr", "pr": "Pr", "pm": "Pm"}


class _Numbers:
    """Parses the numbers of MTL statements (a clear error names the material)."""

    def __init__(self, material: str) -> None:
        self.material = material

    def values(self, st: dict[str, str], key: str) -> list[float] | None:
        if key not in st:
            return None
        try:
            vals = [float(v) for v in st[key].split()]
        except ValueError:
            vals = []
        if not vals or not all(math.isfinite(v) for v in vals):
            raise MeshFormatError(
                f"malformed MTL: material '{self.material}' {_KEYWORDS.get(key, key)} "
                f"'{st[key][:40]}' is not numbers"
            )
        return vals

    def colour(
        self, st: dict[str, str], key: str, default: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        vals = self.values(st, key)
        if vals is None or (vals and st[key].split()[0].lower() in ("spectral", "xyz")):
            return default
        r = vals[0]
        g, b = (vals[1], vals[2]) if len(vals) >= 3 else (r, r)
        return (_clamp01(r), _clamp01(g), _clamp01(b))

    def scalar(self, st: dict[str, str], key: str, default: float | None) -> float | None:
        vals = self.values(st, key)
        return default if vals is None else vals[0]


def _texture_statement(rest: str, material: str, key: str) -> tuple[str, dict[str, list[float]]]:
    """``(file name, {option: values})`` of a texture statement ``[options] file``."""
    tokens = rest.split()
    options: dict[str, list[float]] = {}
    i = 0
    while (
        i < len(tokens)
        and tokens[i].startswith("-")
        and tokens[i].lower()
        in (
            *_OPTION_ARGS,
            "-o",
            "-s",
            "-t",
        )
    ):
        opt = tokens[i].lower()
        i += 1
        count = _OPTION_ARGS.get(opt, 3)
        vals: list[float] = []
        while i < len(tokens) and len(vals) < count:
            if opt == "-clamp":
                vals.append(1.0 if tokens[i].lower() == "on" else 0.0)
            elif opt in ("-imfchan", "-type"):
                vals.append(0.0)
            else:
                try:
                    vals.append(float(tokens[i]))
                except ValueError:
                    if opt in ("-o", "-s", "-t") and vals:
                        break
                    raise MeshFormatError(
                        f"malformed MTL: material '{material}' {key} option {opt} needs a number"
                    ) from None
            i += 1
        options[opt] = vals
    filename = " ".join(tokens[i:])
    if not filename:
        raise MeshFormatError(f"malformed MTL: material '{material}' {key} names no file")
    return filename, options


def _mtl_sampler(options: dict[str, list[float]]) -> Sampler:
    clamp = options.get("-clamp", [0.0])[0] > 0
    wrap = CLAMP_TO_EDGE if clamp else REPEAT
    return Sampler(None, None, wrap, wrap)


def _mtl_transform(
    options: dict[str, list[float]],
) -> tuple[float, float, float, float, float] | None:
    """MTL ``-o``/``-s`` (OBJ UV space, v up) as a glTF texture transform (v down):
    ``v_obj' = s v_obj + o`` is ``v_gltf' = s v_gltf + (1 - s - o)``."""
    if "-o" not in options and "-s" not in options:
        return None
    o = [*options.get("-o", []), 0.0, 0.0][:2]
    s = [*options.get("-s", []), 1.0, 1.0][:2]
    if len(options.get("-s", [])) == 1:
        s[1] = s[0]
    return (o[0], 1.0 - s[1] - o[1], 0.0, s[0], s[1])


def _clamp01(value: float | None) -> float:
    return 0.0 if value is None else min(1.0, max(0.0, float(value)))


class _ImageReader:
    """Reads texture images through the resources once each; a missing file is noted."""

    def __init__(self, resources: Resources | None, notes: list[str]) -> None:
        self.resources = resources
        self.notes = notes
        self.cache: dict[str, Image | None] = {}

    def read(self, name: str, label: str) -> Image | None:
        if name not in self.cache:
            data = None if self.resources is None else self.resources.read(name)
            if data is None:
                self.notes.append(f"{label} not found: not used")
                self.cache[name] = None
            else:
                self.cache[name] = read_image(data, label)
        return self.cache[name]

    def from_bytes(self, key: str, data: bytes, label: str) -> Image:
        image = self.cache.get(key)
        if image is None:
            image = self.cache[key] = read_image(data, label)
        return image


# --------------------------------------------------------------------------- glTF


@dataclass
class GltfSource:
    """A glTF / GLB file split for import: the document, the GLB binary chunk (if any)
    and the external buffers it references (read through the resources)."""

    doc: dict[str, Any]
    binary: bytes | None
    buffers: dict[str, bytes]

    def for_trimesh(self, fmt: str) -> bytes:
        """The file with its materials renamed to tags and its textures withheld."""
        doc = dict(self.doc)
        mats = []
        for i, m in enumerate(doc.get("materials") or []):
            mats.append({"name": f"{TAG}{i}"} if isinstance(m, dict) else m)
        if mats:
            doc["materials"] = mats
        for key in ("textures", "images", "samplers"):
            doc.pop(key, None)
        js = json.dumps(doc, separators=(",", ":")).encode()
        if fmt == "gltf":
            return js
        js += b" " * (-len(js) % 4)
        chunks = struct.pack("<II", len(js), _JSON) + js
        if self.binary is not None:
            chunks += struct.pack("<II", len(self.binary), _BIN) + self.binary
        return struct.pack("<III", _GLB_MAGIC, 2, 12 + len(chunks)) + chunks


def split_gltf(data: bytes, fmt: str, resources: Resources | None) -> GltfSource:
    """The document, binary chunk and external buffers of a glTF (``fmt`` ``gltf``) or
    GLB file; an external buffer that cannot be read is refused."""
    binary = None
    if fmt == "glb":
        raw, binary = _glb_chunks(data)
    else:
        raw = data
    try:
        doc = json.loads(raw)
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshFormatError(f"malformed glTF JSON: {' '.join(str(exc).split())[:120]}") from None
    if not isinstance(doc, dict):
        raise MeshFormatError("malformed glTF JSON: the document is not an object")
    buffers: dict[str, bytes] = {}
    for buf in doc.get("buffers") or []:
        uri = buf.get("uri") if isinstance(buf, dict) else None
        if not isinstance(uri, str) or uri.startswith("data:"):
            continue
        found = None if resources is None else resources.read(unquote(uri))
        if found is None:
            raise MeshFormatError(
                f"glTF references the external file '{uri[:80]}'"
                + (
                    ", which is not beside it"
                    if resources is not None
                    else ": upload a GLB, a .zip with the glTF and its files, or embed the "
                    "buffers as data URIs"
                )
            )
        buffers[uri] = found
    return GltfSource(doc, binary, buffers)


def _glb_chunks(data: bytes) -> tuple[bytes, bytes | None]:
    if len(data) < 20:
        raise MeshFormatError(f"truncated GLB: {len(data)} bytes, header needs 20")
    magic, _version, _length = struct.unpack_from("<III", data, 0)
    if magic != _GLB_MAGIC:
        raise MeshFormatError("not a GLB file (bad magic bytes)")
    size, kind = struct.unpack_from("<II", data, 12)
    if kind != _JSON or 20 + size > len(data):
        raise MeshFormatError("malformed GLB: the first chunk is not a complete JSON chunk")
    raw = data[20 : 20 + size]
    at = 20 + size
    binary = None
    if at + 8 <= len(data):
        bsize, bkind = struct.unpack_from("<II", data, at)
        if bkind == _BIN:
            if at + 8 + bsize > len(data):
                raise MeshFormatError("truncated GLB: the binary chunk runs past the end")
            binary = data[at + 8 : at + 8 + bsize]
    return raw, binary


def gltf_catalogue(src: GltfSource, resources: Resources | None) -> Catalogue:
    """The descriptions of a glTF file's materials, keyed by the tags of
    :meth:`GltfSource.for_trimesh`."""
    cat = Catalogue()
    doc = src.doc
    materials = doc.get("materials") or []
    if not isinstance(materials, list):
        raise MeshFormatError("malformed glTF: 'materials' is not a list")
    reader = _GltfTextures(src, resources, cat.notes)
    names = _unique_names(materials)
    for i, m in enumerate(materials):
        if not isinstance(m, dict):
            raise MeshFormatError(f"malformed glTF: material {i} is not an object")
        try:
            material = _gltf_material(names[i], m, reader)
        except MeshFormatError as exc:
            raise MeshFormatError(f"glTF material {i} ('{names[i]}'): {exc}") from None
        cat.named[f"{TAG}{i}"] = (names[i], material)
        if names[i] == INTERIOR_NAME and cat.interior is None:
            cat.interior = material
    return cat


def _unique_names(materials: list[Any]) -> list[str]:
    raw = [
        m.get("name") if isinstance(m, dict) and isinstance(m.get("name"), str) else None
        for m in materials
    ]
    counts: dict[str, int] = {}
    for n in raw:
        if n:
            counts[n] = counts.get(n, 0) + 1
    return [n if n and counts[n] == 1 else f"{n or 'material'}.{i}" for i, n in enumerate(raw)]


def _gltf_material(name: str, m: dict[str, Any], reader: _GltfTextures) -> Material:
    pbr = _obj(m.get("pbrMetallicRoughness"), "pbrMetallicRoughness")
    normal = _obj(m.get("normalTexture"), "normalTexture")
    occlusion = _obj(m.get("occlusionTexture"), "occlusionTexture")
    for ext in sorted(_obj(m.get("extensions"), "extensions")):
        reader.notes.append(f"material '{name}': extension {ext} is not kept")
    return Material(
        name=name,
        base_color=tuple(pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))),
        base_color_texture=reader.texture(pbr.get("baseColorTexture"), name),
        metallic=pbr.get("metallicFactor", 1.0),
        roughness=pbr.get("roughnessFactor", 1.0),
        metallic_roughness_texture=reader.texture(pbr.get("metallicRoughnessTexture"), name),
        normal_texture=reader.texture(m.get("normalTexture"), name),
        normal_scale=normal.get("scale", 1.0),
        occlusion_texture=reader.texture(m.get("occlusionTexture"), name),
        occlusion_strength=occlusion.get("strength", 1.0),
        emissive=tuple(m.get("emissiveFactor", (0.0, 0.0, 0.0))),
        emissive_texture=reader.texture(m.get("emissiveTexture"), name),
        alpha_mode=m.get("alphaMode", "OPAQUE"),
        alpha_cutoff=m.get("alphaCutoff", 0.5),
        double_sided=bool(m.get("doubleSided", False)),
    )


def _obj(value: Any, what: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise MeshFormatError(f"{what} is not an object")
    return value


class _GltfTextures:
    """Resolves glTF texture infos to :class:`Texture` models (images read once)."""

    def __init__(self, src: GltfSource, resources: Resources | None, notes: list[str]) -> None:
        self.src = src
        self.doc = src.doc
        self.images = _ImageReader(resources, notes)
        self.notes = notes

    def texture(self, info: Any, material: str) -> Texture | None:
        if info is None:
            return None
        info = _obj(info, "a texture reference")
        index = info.get("index")
        textures = self.doc.get("textures") or []
        if not isinstance(index, int) or not 0 <= index < len(textures):
            raise MeshFormatError(f"texture reference {index!r} is not a texture")
        tex = _obj(textures[index], f"texture {index}")
        tex_coord = info.get("texCoord", 0)
        transform = self._transform(info, material)
        if tex_coord != 0 or (transform is not None and transform[1] != 0):
            self.notes.append(
                f"material '{material}': texture {index} reads TEXCOORD_"
                f"{transform[1] if transform and transform[1] else tex_coord}, which is not "
                "imported (only TEXCOORD_0 is); not used"
            )
            return None
        source = tex.get("source")
        if not isinstance(source, int):
            exts = ", ".join(sorted(_obj(tex.get("extensions"), "texture extensions"))) or "none"
            self.notes.append(
                f"material '{material}': texture {index} has no PNG/JPEG source "
                f"(extensions: {exts}); not used"
            )
            return None
        image = self._image(source, material)
        if image is None:
            return None
        return Texture(
            image, self._sampler(tex.get("sampler")), 0, None if transform is None else transform[0]
        )

    def _transform(
        self, info: dict[str, Any], material: str
    ) -> tuple[tuple[float, float, float, float, float], int] | None:
        ext = _obj(info.get("extensions"), "texture extensions").get("KHR_texture_transform")
        if ext is None:
            return None
        ext = _obj(ext, "KHR_texture_transform")
        offset = ext.get("offset", [0.0, 0.0])
        scale = ext.get("scale", [1.0, 1.0])
        try:
            values = (
                float(offset[0]),
                float(offset[1]),
                float(ext.get("rotation", 0.0)),
                float(scale[0]),
                float(scale[1]),
            )
        except (TypeError, ValueError, IndexError, KeyError):
            raise MeshFormatError(
                f"material '{material}': malformed KHR_texture_transform"
            ) from None
        return values, int(ext.get("texCoord", 0) or 0)

    def _sampler(self, index: Any) -> Sampler:
        if index is None:
            return Sampler()
        samplers = self.doc.get("samplers") or []
        if not isinstance(index, int) or not 0 <= index < len(samplers):
            raise MeshFormatError(f"texture sampler {index!r} does not exist")
        s = _obj(samplers[index], f"sampler {index}")
        return Sampler(
            s.get("magFilter"), s.get("minFilter"), s.get("wrapS", REPEAT), s.get("wrapT", REPEAT)
        )

    def _image(self, index: int, material: str) -> Image | None:
        images = self.doc.get("images") or []
        if not 0 <= index < len(images):
            raise MeshFormatError(f"texture source {index} is not an image")
        img = _obj(images[index], f"image {index}")
        label = f"image {index} of material '{material}'"
        key = f"#image{index}"
        if key in self.images.cache:
            return self.images.cache[key]
        if isinstance(img.get("bufferView"), int):
            return self.images.from_bytes(key, self._view(img["bufferView"]), label)
        uri = img.get("uri")
        if not isinstance(uri, str):
            raise MeshFormatError(f"image {index} has neither a bufferView nor a uri")
        if uri.startswith("data:"):
            return self.images.from_bytes(key, _data_uri(uri, label), label)
        found = self.images.read(unquote(uri), f"image '{uri[:80]}' of material '{material}'")
        self.images.cache[key] = found
        return found

    def _view(self, index: int) -> bytes:
        views = self.doc.get("bufferViews") or []
        if not 0 <= index < len(views):
            raise MeshFormatError(f"image bufferView {index} does not exist")
        view = _obj(views[index], f"bufferView {index}")
        buf = self._buffer(view.get("buffer"))
        start = view.get("byteOffset", 0)
        length = view.get("byteLength")
        if not isinstance(start, int) or not isinstance(length, int) or start < 0 or length < 0:
            raise MeshFormatError(f"bufferView {index} has a bad offset or length")
        if start + length > len(buf):
            raise MeshFormatError(f"bufferView {index} runs past the end of its buffer")
        return buf[start : start + length]

    def _buffer(self, index: Any) -> bytes:
        buffers = self.doc.get("buffers") or []
        if not isinstance(index, int) or not 0 <= index < len(buffers):
            raise MeshFormatError(f"buffer {index!r} does not exist")
        uri = _obj(buffers[index], f"buffer {index}").get("uri")
        if uri is None:
            if self.src.binary is None:
                raise MeshFormatError(f"buffer {index} has no uri and the file no binary chunk")
            return self.src.binary
        if not isinstance(uri, str):
            raise MeshFormatError(f"buffer {index} has a bad uri")
        if uri.startswith("data:"):
            return _data_uri(uri, f"buffer {index}")
        return self.src.buffers[uri]


def _data_uri(uri: str, label: str) -> bytes:
    head, _, payload = uri.partition(",")
    if not head.endswith(";base64"):
        raise MeshFormatError(f"{label}: only base64 data URIs are supported")
    try:
        return base64.b64decode(payload, validate=True)
    except (binascii.Error, ValueError):
        raise MeshFormatError(f"{label}: malformed base64 data URI") from None
