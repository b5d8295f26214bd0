"""Bake what a fresh Cleave container needs into the image (run by docker/Dockerfile).

``python bake.py STORE_DIR`` runs the service's own start-up (the one ``cleave serve``
runs before it accepts requests) against a store in ``STORE_DIR``: the built-in patterns
are generated and stored, the sample mesh is prepared, and the engine is warmed by one
fracture, which compiles every numba kernel into ``NUMBA_CACHE_DIR`` (when set).

At run time ``docker/entrypoint.sh`` copies the baked store into an empty local store and
the baked kernel cache into an empty ``NUMBA_CACHE_DIR``, so a new container is ready in a
second or two instead of generating and compiling for half a minute or more.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

from cleave.api.app import startup
from cleave.api.config import Settings
from cleave.api.core import Core
from cleave.store import open_store


def bake(store_dir: str) -> tuple[list[str], int]:
    """Seed ``store_dir`` and warm the engine; the built-in names and the mesh count.

    Start-up runs twice: the first seeds the store (the warm-up fracture then runs on the
    freshly made, in-memory artifacts); the second is exactly a container's start on the
    seeded store, whose artifacts are loaded from their bytes (read-only arrays, which
    numba compiles as other types), so its kernels are in the cache too.
    """
    settings = replace(Settings.from_env(), store=store_dir, seed=True, warm=True)
    for _ in range(2):
        core = Core(settings, open_store(settings.store))
        try:
            startup(core)
            core.flush()
            patterns = core.store.list("patterns")
            names = sorted(a.meta["name"] for a in patterns if a.meta.get("name"))
            meshes = len(core.store.list("meshes"))
        finally:
            core.shutdown()
    return names, meshes


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python bake.py STORE_DIR", file=sys.stderr)
        return 2
    start = time.monotonic()
    names, meshes = bake(argv[0])
    print(
        f"baked {len(names)} built-in patterns and {meshes} mesh(es) into {argv[0]} "
        f"in {time.monotonic() - start:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
