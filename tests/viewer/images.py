"""Checks on screenshots: not blank, and the mesh (or its fragments) in view. An object's
pixels are those that change when the mesh, the fragments and their helpers are hidden
(the page renders the same view without them: floor and background only)."""

from __future__ import annotations

from pathlib import Path

from PIL import Image, ImageChops, ImageStat

#: Grey-level difference above which a pixel belongs to an object.
OBJECT_DIFFERENCE = 12


def luminance(path: Path) -> Image.Image:
    with Image.open(path) as image:
        return image.convert("L")


def variance(path: Path) -> float:
    """The variance of the pixels' luminance (0 for a blank picture)."""
    return float(ImageStat.Stat(luminance(path)).var[0])


def object_fraction(
    path: Path, empty: Path, box: tuple[float, float, float, float] = (0, 0, 1, 1)
) -> float:
    """The fraction of pixels in ``box`` (fractions of the width and height: left, top,
    right, bottom) that differ from the same view without the objects (``empty``)."""
    diff = ImageChops.difference(luminance(path), luminance(empty))
    w, h = diff.size
    crop = diff.crop((int(box[0] * w), int(box[1] * h), int(box[2] * w), int(box[3] * h)))
    counts = crop.histogram()
    return sum(counts[OBJECT_DIFFERENCE + 1 :]) / max(sum(counts), 1)


def check_picture(path: Path, empty: Path, centre: tuple[float, float] | None = None) -> None:
    """Not blank; objects cover a real part of the view; with ``centre`` (fractions), the
    patch there is the mesh."""
    assert variance(path) > 100, f"{path.name} looks blank"
    covered = object_fraction(path, empty)
    assert covered > 0.03, f"{path.name}: the mesh is not in view ({covered:.1%} of the pixels)"
    if centre is not None:
        x, y = centre
        patch = object_fraction(path, empty, (x - 0.03, y - 0.03, x + 0.03, y + 0.03))
        assert patch > 0.9, f"{path.name}: the mesh is not at the view's centre ({patch:.0%})"
