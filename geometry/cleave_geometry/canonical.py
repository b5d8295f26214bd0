"""Canonical JSON: the one byte form Cleave's content hashes and IDs are taken of.

Keys sorted, no spaces, ASCII only (``ensure_ascii``), finite numbers only: equal values
give equal bytes, so a hash of them is an ID. Every ID in Cleave that hashes JSON —
pattern and prepared-mesh file headers, mesh IDs, fracture result IDs, variant-set
IDs — goes through :func:`canonical_json`, and so do the service's stored records,
manifests, JSON bodies and stream frames.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

_COMPACT = (",", ":")
_SPACED = (", ", ": ")


def canonical_json(obj: Any, *, spaced: bool = False) -> bytes:
    """``obj`` as canonical JSON bytes (sorted keys, compact, ASCII, finite).

    ``spaced`` keeps ``json.dumps``' default separators (``", "`` and ``": "``), the form
    variant-set IDs and the stores' record files were defined with (compact would change
    every ``vset_`` ID and every record's bytes).
    Raises :class:`ValueError` for NaN or infinite numbers (and for circular values),
    :class:`TypeError` for values JSON cannot hold.
    """
    text = json.dumps(
        obj,
        sort_keys=True,
        separators=_SPACED if spaced else _COMPACT,
        ensure_ascii=True,
        allow_nan=False,
    )
    return text.encode("ascii")


def content_id(prefix: str, obj: Any, length: int = 32, *, spaced: bool = False) -> str:
    """``prefix`` + the first ``length`` hex digits of the SHA-256 of
    :func:`canonical_json` of ``obj``."""
    return prefix + hashlib.sha256(canonical_json(obj, spaced=spaced)).hexdigest()[:length]


__all__ = ["canonical_json", "content_id"]
