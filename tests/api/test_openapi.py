"""The checked-in contract equals the app's spec, and documents what clients need."""

from __future__ import annotations

import json
from typing import Any

from cleave.api import frames
from cleave.api.openapi import SPEC_PATH, spec_text


def _spec() -> dict[str, Any]:
    spec: dict[str, Any] = json.loads(SPEC_PATH.read_text(encoding="utf-8"))
    return spec


def test_checked_in_spec_matches_the_app() -> None:
    assert SPEC_PATH.read_text(encoding="utf-8") == spec_text(), (
        "openapi/openapi.json is out of date: run `.venv/bin/python -m cleave.api.openapi`"
    )


def test_operation_ids_are_stable_and_unique() -> None:
    ops = [op["operationId"] for item in _spec()["paths"].values() for op in item.values()]
    assert len(ops) == len(set(ops))
    assert {"createPattern", "uploadMesh", "fractureMesh", "fractureFragment", "getJob"} <= set(ops)


def test_binary_media_types_and_frame_format_are_described() -> None:
    spec = _spec()
    fracture = spec["paths"]["/v1/meshes/{mesh_id}/fracture"]["post"]
    content = fracture["responses"]["200"]["content"]
    assert set(content) == {frames.MEDIA_TYPE, "model/gltf-binary"}
    assert all(c["schema"]["format"] == "binary" for c in content.values())
    assert "HEAD" in spec["info"]["description"] and "FAIL" in spec["info"]["description"]
    assert "little-endian" in spec["info"]["description"]
    upload = spec["paths"]["/v1/meshes"]["post"]["requestBody"]["content"]
    assert {"model/obj", "model/gltf-binary", "multipart/form-data"} <= set(upload)
    pattern = spec["paths"]["/v1/patterns"]["post"]["requestBody"]["content"]
    assert set(pattern) == {"application/json", "application/vnd.cleave.pattern"}


def test_every_error_response_is_problem_json() -> None:
    for item in _spec()["paths"].values():
        for op in item.values():
            for code, response in op["responses"].items():
                if code[0] in "45":
                    assert list(response["content"]) == ["application/problem+json"], (op, code)
