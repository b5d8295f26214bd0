"""Write ``cleave_client/_sync.py`` from ``cleave_client/_async.py`` (as httpcore does).

    python clients/python/scripts/unasync.py            # rewrite _sync.py
    python clients/python/scripts/unasync.py --check    # exit 1 if _sync.py is stale

The async client is the one source: each rule below, applied in order to the whole file,
turns an asynchronous construct into its synchronous twin (``await x`` -> ``x``,
``async for`` -> ``for``, ``AsyncClient`` -> ``Client``, ``aiter_bytes`` ->
``iter_bytes``…). Needs only the standard library.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "cleave_client"
SOURCE = PACKAGE / "_async.py"
TARGET = PACKAGE / "_sync.py"
BANNER = "# Generated from _async.py by clients/python/scripts/unasync.py: do not edit.\n"

RULES: list[tuple[str, str]] = [
    (r"^import asyncio\n", ""),
    (r"\bawait asyncio\.sleep\(", "time.sleep("),
    (r"\bThe asynchronous\b", "The synchronous"),
    (r"\bAbstractAsyncContextManager\b", "AbstractContextManager"),
    (r"\bAsyncBaseTransport\b", "BaseTransport"),
    (r"\bAsyncIterator\b", "Iterator"),
    (r"\bAsyncClient\b", "Client"),
    (r"\bAsyncFractureStream\b", "FractureStream"),
    (r"\basync (def|for|with)\b", r"\1"),
    (r"\bawait ", ""),
    (r"\b__a(enter|exit|iter)__\b", r"__\1__"),
    (r"\baclose\b", "close"),
    (r"\baread\b", "read"),
    (r"\baiter_bytes\b", "iter_bytes"),
    (r"\banext\(", "next("),
    (r"\bStopAsyncIteration\b", "StopIteration"),
]


def unasync(source: str) -> str:
    """The synchronous module for the asynchronous one."""
    for pattern, replacement in RULES:
        source = re.sub(pattern, replacement, source, flags=re.MULTILINE)
    return BANNER + source


def main(argv: list[str] | None = None) -> int:
    """Write (or ``--check``) ``_sync.py``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fail if _sync.py is stale")
    args = parser.parse_args(argv)
    expected = unasync(SOURCE.read_text(encoding="utf-8"))
    if args.check:
        if not TARGET.exists() or TARGET.read_text(encoding="utf-8") != expected:
            print(f"{TARGET} is stale: run {Path(__file__).name}", file=sys.stderr)
            return 1
        return 0
    TARGET.write_text(expected, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
