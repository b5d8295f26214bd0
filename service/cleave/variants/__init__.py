"""Swap variants: pre-fractured versions of a mesh at impact sites spread over its surface,
and the lookup that picks the best one for a reported impact."""

from cleave.variants.build import VARIANTS_VERSION, Variant, VariantSet, build_variants
from cleave.variants.manifest import read_manifest, write_variant_dir
from cleave.variants.pick import SwapAnswer, VariantIndex
from cleave.variants.sites import surface_sites

__all__ = [
    "VARIANTS_VERSION",
    "SwapAnswer",
    "Variant",
    "VariantIndex",
    "VariantSet",
    "build_variants",
    "read_manifest",
    "surface_sites",
    "write_variant_dir",
]
