"""Materials of a mesh: the glTF 2.0 metallic-roughness description of each material,
with its textures, their samplers and their images (kept as the source's PNG / JPEG bytes).

A :class:`MaterialSet` is aligned with :attr:`SurfaceMesh.material_names`: entry ``i``
describes material ``i`` (``None``: nothing is known, the GLB writer uses a flat grey).
Images are validated with Pillow (format, dimensions, integrity) and never re-encoded.
"""

from __future__ import annotations

import hashlib
import io
import math
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

from cleave.errors import MeshFormatError, MeshLimitError

#: Name of the material of cut faces (a source material of this name styles them).
INTERIOR_NAME = "cleave:interior"

#: Largest image side (pixels) and file size accepted for a texture.
MAX_IMAGE_SIDE = 8192
MAX_IMAGE_BYTES = 32 * 1024 * 1024

#: glTF sampler enums.
NEAREST, LINEAR = 9728, 9729
MIN_FILTERS = (9728, 9729, 9984, 9985, 9986, 9987)
MAG_FILTERS = (NEAREST, LINEAR)
REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
WRAPS = (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT)
ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")

#: Texture slots of a material, in output order.
SLOTS = (
    "base_color_texture",
    "metallic_roughness_texture",
    "normal_texture",
    "occlusion_texture",
    "emissive_texture",
)

_MIME = {"PNG": "image/png", "JPEG": "image/jpeg"}


@dataclass(frozen=True, eq=False)
class Image:
    """A texture image: its original file bytes, media type and size in pixels."""

    data: bytes = field(repr=False)
    mime_type: str
    width: int
    height: int
    sha256: str = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "sha256", hashlib.sha256(self.data).hexdigest())


@dataclass(frozen=True)
class Sampler:
    """glTF texture sampler: filters (``None``: the viewer chooses) and wrap modes."""

    mag_filter: int | None = None
    min_filter: int | None = None
    wrap_s: int = REPEAT
    wrap_t: int = REPEAT

    def __post_init__(self) -> None:
        if self.mag_filter is not None and self.mag_filter not in MAG_FILTERS:
            raise MeshFormatError(f"sampler magFilter {self.mag_filter!r} is not a glTF filter")
        if self.min_filter is not None and self.min_filter not in MIN_FILTERS:
            raise MeshFormatError(f"sampler minFilter {self.min_filter!r} is not a glTF filter")
        for wrap in (self.wrap_s, self.wrap_t):
            if wrap not in WRAPS:
                raise MeshFormatError(f"sampler wrap mode {wrap!r} is not a glTF wrap mode")

    def to_gltf(self) -> dict[str, int]:
        """The glTF ``samplers[]`` entry (filters omitted when unset)."""
        out = {"wrapS": self.wrap_s, "wrapT": self.wrap_t}
        if self.mag_filter is not None:
            out["magFilter"] = self.mag_filter
        if self.min_filter is not None:
            out["minFilter"] = self.min_filter
        return out


@dataclass(frozen=True, eq=False)
class Texture:
    """A texture reference: image, sampler, the UV set it reads (``TEXCOORD_n``) and an
    optional ``KHR_texture_transform`` ``(offset u, offset v, rotation, scale u, scale v)``
    in glTF UV space."""

    image: Image
    sampler: Sampler = Sampler()
    tex_coord: int = 0
    transform: tuple[float, float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.transform is not None:
            values = tuple(float(v) for v in self.transform)
            if len(values) != 5 or not all(math.isfinite(v) for v in values):
                raise MeshFormatError("a texture transform must be five finite numbers")
            object.__setattr__(self, "transform", values)


@dataclass(frozen=True, eq=False)
class Material:
    """One glTF metallic-roughness material; defaults are glTF's."""

    name: str
    base_color: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    base_color_texture: Texture | None = None
    metallic: float = 1.0
    roughness: float = 1.0
    metallic_roughness_texture: Texture | None = None
    normal_texture: Texture | None = None
    normal_scale: float = 1.0
    occlusion_texture: Texture | None = None
    occlusion_strength: float = 1.0
    emissive: tuple[float, float, float] = (0.0, 0.0, 0.0)
    emissive_texture: Texture | None = None
    alpha_mode: str = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "base_color", _unit_tuple(self.base_color, 4, "base colour"))
        object.__setattr__(self, "emissive", _unit_tuple(self.emissive, 3, "emissive colour"))
        for name in ("metallic", "roughness", "occlusion_strength"):
            object.__setattr__(self, name, _unit(getattr(self, name), name))
        for name in ("normal_scale", "alpha_cutoff"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise MeshFormatError(f"material {self.name!r}: {name} must be a finite number")
            object.__setattr__(self, name, float(value))
        if self.alpha_cutoff < 0:
            raise MeshFormatError(f"material {self.name!r}: alpha cutoff must be ≥ 0")
        if self.alpha_mode not in ALPHA_MODES:
            raise MeshFormatError(f"material {self.name!r}: alpha mode {self.alpha_mode!r}")

    def textures(self) -> Iterator[tuple[str, Texture]]:
        """``(slot, texture)`` of every texture the material uses, in :data:`SLOTS` order."""
        for slot in SLOTS:
            tex = getattr(self, slot)
            if tex is not None:
                yield slot, tex

    @property
    def has_normal_map(self) -> bool:
        """Whether the material has a normal texture (its primitives need tangents)."""
        return self.normal_texture is not None


@dataclass(frozen=True, eq=False)
class MaterialSet:
    """Material descriptions aligned with a mesh's material names (``None``: unknown)."""

    materials: tuple[Material | None, ...]

    def images(self) -> tuple[Image, ...]:
        """Every distinct image (by content) in order of first use."""
        seen: dict[str, Image] = {}
        for mat in self.materials:
            for _slot, tex in mat.textures() if mat is not None else ():
                seen.setdefault(tex.image.sha256, tex.image)
        return tuple(seen.values())

    def get(self, index: int) -> Material | None:
        """The description of material ``index`` (``None`` past the end)."""
        return self.materials[index] if 0 <= index < len(self.materials) else None

    def padded(self, count: int) -> MaterialSet:
        """The set with ``None`` entries up to ``count`` materials."""
        extra = max(0, count - len(self.materials))
        return MaterialSet((*self.materials, *([None] * extra)))

    def with_material(self, index: int, material: Material | None) -> MaterialSet:
        """The set with entry ``index`` replaced (padded with ``None`` as needed)."""
        mats = list(self.padded(index + 1).materials)
        mats[index] = material
        return MaterialSet(tuple(mats))

    @property
    def textured(self) -> bool:
        """Whether any material has a texture."""
        return any(m is not None and any(True for _ in m.textures()) for m in self.materials)

    def to_json(self) -> dict[str, Any]:
        """The set as JSON: materials with images as indices into ``images`` (the
        artifact header's form; the image bytes are stored apart)."""
        index = {img.sha256: k for k, img in enumerate(self.images())}
        return {
            "materials": [None if m is None else _material_json(m, index) for m in self.materials],
            "images": [
                {"mime_type": i.mime_type, "width": i.width, "height": i.height, "sha256": i.sha256}
                for i in self.images()
            ],
        }

    @classmethod
    def from_json(cls, doc: Any, image_data: Sequence[bytes]) -> MaterialSet:
        """Inverse of :meth:`to_json` given the images' bytes (checked against their hash)."""
        if not isinstance(doc, dict):
            raise MeshFormatError("prepared-mesh materials are not a JSON object")
        metas = doc.get("images", [])
        if not isinstance(metas, list) or len(metas) != len(image_data):
            raise MeshFormatError("prepared-mesh material images do not match the image table")
        images = [_stored_image(m, d) for m, d in zip(metas, image_data, strict=True)]
        mats = doc.get("materials", [])
        if not isinstance(mats, list):
            raise MeshFormatError("prepared-mesh materials are not a list")
        return cls(tuple(None if m is None else _material_from_json(m, images) for m in mats))


def read_image(data: bytes, label: str, max_bytes: int = MAX_IMAGE_BYTES) -> Image:
    """A validated PNG or JPEG :class:`Image` of ``data`` (``label`` names it in errors).

    The size is checked before decoding (bytes, then the header's dimensions); PNGs are
    verified chunk by chunk (CRCs), JPEGs decoded at 1/8 scale, so a truncated or
    corrupted file is refused without decoding it at full size.
    """
    from PIL import Image as PILImage
    from PIL import UnidentifiedImageError

    if len(data) > max_bytes:
        raise MeshLimitError(f"{label} is {len(data)} bytes, over the limit of {max_bytes}")
    fmt: str | None = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", PILImage.DecompressionBombWarning)
            with PILImage.open(io.BytesIO(data)) as img:
                fmt, (width, height) = img.format, img.size
                if fmt not in _MIME:
                    raise MeshFormatError(f"{label} is a {fmt} image; textures must be PNG or JPEG")
                if max(width, height) > MAX_IMAGE_SIDE:
                    raise MeshLimitError(
                        f"{label} is {width}×{height} pixels, over the limit of {MAX_IMAGE_SIDE}"
                    )
                if fmt == "PNG":
                    img.verify()
                else:
                    img.draft("RGB", (max(1, width // 8), max(1, height // 8)))
                    img.load()
    except (MeshFormatError, MeshLimitError):
        raise
    except UnidentifiedImageError:
        raise MeshFormatError(f"{label} is not a PNG or JPEG image") from None
    except Exception as exc:  # Pillow raises OSError, SyntaxError, ValueError, … on bad data
        text = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise MeshFormatError(f"{label} is a corrupted {fmt or 'image'}: {text}") from None
    if width < 1 or height < 1:
        raise MeshFormatError(f"{label} has no pixels")
    return Image(bytes(data), _MIME[fmt], int(width), int(height))


def _unit(value: Any, what: str) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= 1):
        raise MeshFormatError(f"{what} must be a number in [0, 1], got {value!r}")
    return float(value)


def _unit_tuple(values: Any, count: int, what: str) -> Any:
    try:
        items = tuple(values)
    except TypeError:
        raise MeshFormatError(f"{what} must be {count} numbers in [0, 1]") from None
    if len(items) != count:
        raise MeshFormatError(f"{what} must be {count} numbers in [0, 1], got {len(items)}")
    return tuple(_unit(v, what) for v in items)


_SCALARS = tuple(
    f.name for f in fields(Material) if f.name != "name" and not f.name.endswith("_texture")
)


def _material_json(m: Material, index: dict[str, int]) -> dict[str, Any]:
    out: dict[str, Any] = {"name": m.name}
    for name in _SCALARS:
        value = getattr(m, name)
        out[name] = list(value) if isinstance(value, tuple) else value
    for slot, tex in m.textures():
        s = tex.sampler
        out[slot] = {
            "image": index[tex.image.sha256],
            "tex_coord": tex.tex_coord,
            "sampler": [s.mag_filter, s.min_filter, s.wrap_s, s.wrap_t],
            "transform": None if tex.transform is None else list(tex.transform),
        }
    return out


def _material_from_json(doc: Any, images: Sequence[Image]) -> Material:
    if not isinstance(doc, dict) or not isinstance(doc.get("name"), str):
        raise MeshFormatError("prepared-mesh material entry is malformed")
    kwargs: dict[str, Any] = {k: doc[k] for k in _SCALARS if k in doc}
    for k in ("base_color", "emissive"):
        if k in kwargs:
            kwargs[k] = tuple(kwargs[k])
    for slot in SLOTS:
        ref = doc.get(slot)
        if ref is None:
            continue
        try:
            mag, mn, ws, wt = ref["sampler"]
            image = images[int(ref["image"])]
            transform = ref.get("transform")
            kwargs[slot] = Texture(
                image,
                Sampler(mag, mn, ws, wt),
                int(ref["tex_coord"]),
                None if transform is None else tuple(transform),
            )
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise MeshFormatError(f"prepared-mesh texture {slot} is malformed: {exc}") from None
    try:
        return Material(name=doc["name"], **kwargs)
    except TypeError as exc:
        raise MeshFormatError(f"prepared-mesh material is malformed: {exc}") from None


def _stored_image(meta: Any, data: bytes) -> Image:
    if not isinstance(meta, dict):
        raise MeshFormatError("prepared-mesh image entry is malformed")
    image = Image(bytes(data), str(meta.get("mime_type")), int(meta["width"]), int(meta["height"]))
    if image.sha256 != meta.get("sha256") or image.mime_type not in _MIME.values():
        raise MeshFormatError("prepared-mesh image does not match its recorded hash or type")
    return image


def restyled(base: Material, name: str | None, colour: Any, texture: Image | None) -> Material:
    """``base`` with the given name, base colour and base-colour texture (those given)."""
    changes: dict[str, Any] = {}
    if name is not None:
        changes["name"] = name
    if colour is not None:
        changes["base_color"] = tuple(colour)
        changes["alpha_mode"] = "BLEND" if colour[3] < 1 else "OPAQUE"
    if texture is not None:
        changes["base_color_texture"] = Texture(texture)
    return replace(base, **changes) if changes else base


#: What faces without a description look like: flat grey exteriors, brown cut faces.
DEFAULT_EXTERIOR = Material("default", (0.8, 0.8, 0.8, 1.0), metallic=0.0, roughness=0.9)
DEFAULT_INTERIOR = Material(INTERIOR_NAME, (0.55, 0.35, 0.25, 1.0), metallic=0.0, roughness=0.9)


@dataclass(frozen=True, eq=False)
class InteriorStyle:
    """A request's styling of the cut faces: output name, base colour and base-colour
    texture (each ``None``: kept from the mesh's interior material, else the default)."""

    name: str | None = None
    colour: tuple[float, float, float, float] | None = None
    texture: Image | None = None

    def apply(self, base: Material | None) -> Material:
        """``base`` (default :data:`DEFAULT_INTERIOR`) restyled."""
        return restyled(base or DEFAULT_INTERIOR, self.name, self.colour, self.texture)
