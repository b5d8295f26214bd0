"""The contract scenario (``SCENARIO.md``) run with the Python client.

Usage: ``python -m tests.contract.scenario_python BASE_URL API_KEY SPOT_OBJ_PATH``
"""

from __future__ import annotations

import json
import sys
from typing import Any

from cleave_client import APIError, Client

IMPACT = (0.1, 0.2, 0.3)
UNKNOWN_MESH = "mesh_" + "0" * 32
UNKNOWN_PATTERN = "pat_" + "0" * 32


def _problem(case: str, err: APIError) -> dict[str, Any]:
    return {"case": case, "status": err.status, "type": err.type}


def _expect_error(case: str, call: Any) -> dict[str, Any]:
    try:
        call()
    except APIError as err:
        return _problem(case, err)
    raise SystemExit(f"{case}: the request succeeded but should have failed")


def run(base_url: str, api_key: str, spot: str) -> dict[str, Any]:
    """Every step of the scenario; the output document."""
    doc: dict[str, Any] = {}
    with Client(base_url, api_key=api_key) as cleave, Client(base_url) as anonymous:
        mesh = cleave.upload_mesh(spot)
        doc["mesh"] = {"id": mesh["id"], "triangles": mesh["triangles"]}

        pattern = cleave.create_pattern("uniform", 24, seed=7)
        doc["pattern"] = {"id": pattern["id"], "cells": pattern["cells"]}

        frames: list[tuple[dict[str, Any], bytes]] = []
        with cleave.fracture(mesh["id"], pattern["id"], IMPACT, seed=3) as stream:
            for fragment in stream:
                frames.append((fragment.meta, fragment.glb))
            head, tail, result_id = stream.header, stream.trailer, stream.result_id
        assert tail is not None and result_id is not None
        doc["fracture"] = {
            "result_id": result_id,
            "head_cells": head["cells"],
            "fragments": [
                {"id": m["id"], "cell": m["cell"], "triangles": m["triangles"], "glb_bytes": len(g)}
                for m, g in frames
            ],
            "tail_fragments": tail["fragments"],
        }

        reads = []
        for meta, glb in frames:
            info = cleave.get_fragment(meta["id"])
            data = cleave.download_fragment(meta["id"])
            if info["id"] != meta["id"] or data != glb:
                raise SystemExit(f"fragment {meta['id']}: stored bytes differ from the stream")
            reads.append({"id": meta["id"], "glb_bytes": len(data)})
        doc["fragment_reads"] = reads
        doc["result_glb_bytes"] = len(cleave.download_result(result_id))

        variant_set = cleave.build_variants(mesh["id"], "uniform-200", 4, seed=0)
        swap = cleave.swap(mesh["id"], (0.0, 0.5, 0.0))
        doc["swap"] = {
            "set_id": variant_set["id"],
            "variant_id": swap["variant_id"],
            "variant_bytes": len(cleave.download_variant(swap["variant_id"])),
        }

        doc["errors"] = [
            _expect_error("unknown_mesh", lambda: cleave.get_mesh(UNKNOWN_MESH)),
            _expect_error("bad_pattern", lambda: cleave.create_pattern("uniform", 0)),
            _expect_error(
                "no_api_key",
                lambda: list(anonymous.fracture(mesh["id"], pattern["id"], IMPACT, seed=3)),
            ),
            _expect_error(
                "unknown_pattern",
                lambda: list(cleave.fracture(mesh["id"], UNKNOWN_PATTERN, IMPACT, seed=3)),
            ),
            _expect_error("bad_stream_ref", lambda: cleave.get_fragment("not-an-id")),
        ]
    return doc


def main(argv: list[str]) -> int:
    """Run the scenario and print its document."""
    if len(argv) != 3:
        print("usage: scenario_python BASE_URL API_KEY SPOT_OBJ_PATH", file=sys.stderr)
        return 2
    print(json.dumps(run(*argv), sort_keys=True, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
