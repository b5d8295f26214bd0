"""The checked-in contract: ``python -m cleave.api.openapi`` writes ``openapi/openapi.json``
from the app; ``tests/api/test_openapi.py`` fails when the two differ."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cleave.api.app import create_app
from cleave.api.config import Settings

SPEC_PATH = Path(__file__).resolve().parents[3] / "openapi" / "openapi.json"


def spec_text() -> str:
    """The app's OpenAPI document as canonical, indented JSON."""
    app = create_app(Settings(seed=False, warm=False))
    return json.dumps(app.openapi(), indent=2, sort_keys=True, ensure_ascii=False) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the spec (or, with ``--check``, exit 1 if the checked-in file differs)."""
    args = sys.argv[1:] if argv is None else argv
    text = spec_text()
    if "--check" in args:
        current = SPEC_PATH.read_text(encoding="utf-8") if SPEC_PATH.is_file() else ""
        return 0 if current == text else 1
    SPEC_PATH.write_text(text, encoding="utf-8")
    print(f"wrote {SPEC_PATH}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
