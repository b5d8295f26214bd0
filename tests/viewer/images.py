"""Checks on screenshots: not blank, and the mesh (or its fragments) in view."""

from __future__ import annotations

from pathlib import Path

from PIL import Image, ImageStat

#: Luminance above which a pixel is the mesh or a fragment: the background (0x1d2127)
#: and the floor (0x3a4049, lit) stay well below it, the mesh's grey and the interior
#: faces' brown well above.
OBJECT_LUMINANCE = 100


def luminance(path: Path) -> Image.Image:
    with Image.open(path) as image:
        return image.convert("L")


def variance(path: Path) -> float:
    """The variance of the pixels' luminance (0 for a blank picture)."""
    return float(ImageStat.Stat(luminance(path)).var[0])


def object_fraction(path: Path, box: tuple[float, float, float, float] = (0, 0, 1, 1)) -> float:
    """The fraction of pixels in ``box`` (fractions of the width and height: left, top,
    right, bottom) bright enough to be the mesh or a fragment."""
    gray = luminance(path)
    w, h = gray.size
    crop = gray.crop((int(box[0] * w), int(box[1] * h), int(box[2] * w), int(box[3] * h)))
    counts = crop.histogram()
    return sum(counts[OBJECT_LUMINANCE + 1 :]) / max(sum(counts), 1)


def check_picture(path: Path, centre: tuple[float, float] | None = None) -> None:
    """Not blank; objects cover a real part of the view (the pattern inset, bottom right,
    left out); with ``centre`` (fractions), the patch there is the mesh."""
    assert variance(path) > 100, f"{path.name} looks blank"
    covered = object_fraction(path, (0, 0, 0.62, 1))
    assert covered > 0.03, f"{path.name}: the mesh is not in view ({covered:.1%} of the pixels)"
    if centre is not None:
        x, y = centre
        patch = object_fraction(path, (x - 0.03, y - 0.03, x + 0.03, y + 0.03))
        assert patch > 0.9, f"{path.name}: the mesh is not at the view's centre ({patch:.0%})"
