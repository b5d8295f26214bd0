"""The image's HEALTHCHECK: exit 0 when ``GET /healthz`` answers 200, else 1.

The slim image has no curl; this uses the standard library only. It asks the port the
service listens on (``CLEAVE_PORT``, default 8000) on the loopback interface.
"""

from __future__ import annotations

import os
import sys
import urllib.request


def main() -> int:
    port = os.environ.get("CLEAVE_PORT") or "8000"
    url = f"http://127.0.0.1:{port}/healthz"
    try:
        # urlopen raises for any status outside 2xx (HTTPError is an OSError too)
        with urllib.request.urlopen(url, timeout=4) as resp:
            status = resp.status
    except OSError as exc:
        print(f"unhealthy: {url}: {exc}", file=sys.stderr)
        return 1
    if status != 200:
        print(f"unhealthy: {url}: HTTP {status}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
