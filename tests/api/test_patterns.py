"""``/v1/patterns``: generation, upload, listing, metadata, file, cells, caching."""

from __future__ import annotations

from fastapi.testclient import TestClient

import cleave_patterns as cp
from tests.api.conftest import AppClient, assert_problem

PARAMS = {"kind": "clustered", "cells": 40, "seed": 7, "bias": 1.5}
PATTERN_MEDIA = "application/vnd.cleave.pattern"


def test_same_parameters_same_id(client: TestClient) -> None:
    first = client.post("/v1/patterns", json=PARAMS)
    assert first.status_code == 201, first.text
    info = first.json()
    assert first.headers["location"] == f"/v1/patterns/{info['id']}"
    assert info["kind"] == "clustered" and info["cells"] == 40 and info["seed"] == 7
    assert info["params"]["bias"] == 1.5 and info["params"]["clusters"] == 0
    again = client.post("/v1/patterns", json=PARAMS)
    assert again.status_code == 200 and again.json()["id"] == info["id"]
    expected = cp.generate(cp.PatternSpec.create("clustered", 40, 7, bias=1.5))
    assert info["id"] == expected.id


def test_upload_file_and_download(client: TestClient) -> None:
    pattern = cp.generate(cp.PatternSpec.create("grid", 8, 3, jitter=0.1))
    data = cp.to_bytes(pattern)
    up = client.post("/v1/patterns", content=data, headers={"content-type": PATTERN_MEDIA})
    assert up.status_code == 201, up.text
    pid = up.json()["id"]
    assert pid == cp.pattern_id(data)
    assert (
        client.post(
            "/v1/patterns", content=data, headers={"content-type": PATTERN_MEDIA}
        ).status_code
        == 200
    )
    down = client.get(f"/v1/patterns/{pid}/file")
    assert down.status_code == 200 and down.content == data
    assert down.headers["content-type"] == PATTERN_MEDIA
    listed = client.get("/v1/patterns").json()["patterns"]
    assert [p["id"] for p in listed] == [pid]


def test_metadata_cells_and_caching(client: TestClient) -> None:
    pid = client.post("/v1/patterns", json={"kind": "uniform", "cells": 12}).json()["id"]
    for path, tag in (("", "json"), ("/file", "cpat"), ("/cells", "cells")):
        r = client.get(f"/v1/patterns/{pid}{path}")
        assert r.status_code == 200
        assert r.headers["etag"] == f'"{pid}.{tag}"'
        assert r.headers["cache-control"] == "public, max-age=31536000, immutable"
        again = client.get(
            f"/v1/patterns/{pid}{path}", headers={"if-none-match": r.headers["etag"]}
        )
        assert again.status_code == 304 and again.content == b""
        assert again.headers["etag"] == r.headers["etag"]
        weak = client.get(
            f"/v1/patterns/{pid}{path}", headers={"if-none-match": "W/" + r.headers["etag"]}
        )
        assert weak.status_code == 304
        other = client.get(f"/v1/patterns/{pid}{path}", headers={"if-none-match": '"other"'})
        assert other.status_code == 200
    cells = client.get(f"/v1/patterns/{pid}/cells").json()
    assert len(cells["cells"]) == 12 and cells["id"] == pid
    assert abs(sum(c["volume"] for c in cells["cells"]) - 8.0) < 1e-9


def test_builtins_are_seeded_with_names(seeded: TestClient) -> None:
    listed = {p["name"]: p for p in seeded.get("/v1/patterns").json()["patterns"] if p["name"]}
    assert set(listed) == {b.name for b in cp.BUILTINS}
    assert listed["uniform-200"]["cells"] == 200
    assert listed["uniform-200"]["id"] == cp.build("uniform-200").id


def test_every_kind_accepted(client: TestClient) -> None:
    bodies = [
        {"kind": "uniform", "cells": 5},
        {"kind": "clustered", "cells": 6, "clusters": 2, "cluster_radius": 0.2},
        {"kind": "radial", "cells": 20, "sectors": 5, "region": "sphere"},
        {"kind": "lloyd", "cells": 6, "iterations": 2},
        {"kind": "anisotropic", "cells": 6, "scale": [1, 1, 3], "rotation": [0, 45, 0]},
        {"kind": "grid", "cells": 8, "dims": [2, 2, 2], "stagger": True},
        {"kind": "points", "points": [[0, 0, 0], [0.5, 0.5, 0.5]]},
    ]
    for body in bodies:
        r = client.post("/v1/patterns", json=body)
        assert r.status_code == 201, (body, r.text)
        assert r.json()["kind"] == body["kind"]


def test_invalid_parameters(client: TestClient) -> None:
    r = client.post("/v1/patterns", json={"kind": "clustered", "cells": 10, "bias": 50})
    body = assert_problem(r, 422, "validation-error", "bias", "less than or equal to 10")
    assert body["errors"][0]["location"].endswith("bias")
    r = client.post("/v1/patterns", json={"kind": "uniform", "cells": 10, "bias": 1})
    assert_problem(r, 422, "validation-error", "bias", "Extra inputs")
    r = client.post("/v1/patterns", json={"kind": "wood", "cells": 10})
    assert_problem(r, 422, "validation-error", "kind")
    # Domain validation (PatternError) the schema cannot express:
    r = client.post("/v1/patterns", json={"kind": "grid", "cells": 10, "dims": [2, 2, 2]})
    assert_problem(r, 422, "bad-pattern", "dims", "cells is 10")
    r = client.post("/v1/patterns", json={"kind": "points", "points": [[0, 0, 0], [0, 0, 0]]})
    assert_problem(r, 422, "bad-pattern")


def test_malformed_json_is_400(client: TestClient) -> None:
    r = client.post(
        "/v1/patterns", content=b'{"kind": ', headers={"content-type": "application/json"}
    )
    assert_problem(r, 400, "bad-request", "Invalid JSON")


def test_corrupt_pattern_file_is_422(client: TestClient) -> None:
    data = bytearray(cp.to_bytes(cp.generate(cp.PatternSpec.create("uniform", 4, 1))))
    data[40] ^= 0xFF
    r = client.post("/v1/patterns", content=bytes(data), headers={"content-type": PATTERN_MEDIA})
    assert_problem(r, 422, "bad-pattern-file")
    r = client.post("/v1/patterns", content=b"nope", headers={"content-type": PATTERN_MEDIA})
    assert_problem(r, 422, "bad-pattern-file")


def test_generation_limit(make_client: AppClient) -> None:
    small = make_client(max_pattern_cells=10)
    r = small.post("/v1/patterns", json={"kind": "uniform", "cells": 11})
    body = assert_problem(r, 422, "pattern-too-large", "limit of 10", "upload")
    assert body["limit"] == 10


def test_unsupported_media_type(client: TestClient) -> None:
    r = client.post("/v1/patterns", content=b"kind=uniform", headers={"content-type": "text/plain"})
    body = assert_problem(r, 415, "unsupported-media-type", "text/plain")
    assert body["accepted"] == ["application/json", PATTERN_MEDIA]


def test_unknown_and_malformed_ids(client: TestClient) -> None:
    r = client.get("/v1/patterns/pat_" + "0" * 32)
    assert_problem(r, 404, "not-found", "no pattern pat_" + "0" * 32)
    for bad in ("pat_123", "..%2F..%2Fetc%2Fpasswd", "pat_" + "G" * 32):
        r = client.get(f"/v1/patterns/{bad}/file")
        assert r.status_code in (404, 422), r.text
        assert r.headers["content-type"].startswith("application/problem+json")
    r = client.get("/v1/patterns/pat_123")
    assert_problem(r, 422, "validation-error", "pattern_id")


def test_a_pattern_generated_by_another_replica_is_found_in_the_store(
    make_client: AppClient,
) -> None:
    """Replicas share the store: a spec another replica generated is not refused as over
    this one's limit, nor generated again; one deleted elsewhere is no longer named."""
    from dataclasses import replace

    from cleave.api.services.patterns import Patterns, spec_key

    client = make_client()
    core = client.app.state.core
    other = Patterns(replace(core.settings, max_pattern_cells=10), core.store, core.pool)
    made = client.post("/v1/patterns", json={"kind": "uniform", "cells": 12, "seed": 5})
    assert made.status_code in (200, 201), made.text
    pid = made.json()["id"]
    spec = cp.PatternSpec.create("uniform", 12, 5)
    other.check_size(spec)  # no 422 although over its limit: the store has it
    assert other.create(spec).artifact.id == pid
    core.store.delete("patterns", pid)
    assert other._known_spec(spec_key(spec)) is None
