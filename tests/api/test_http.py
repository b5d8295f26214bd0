"""HTTP helpers: content negotiation and conditional requests."""

from __future__ import annotations

import pytest
from starlette.requests import Request

from cleave.api.errors import NotAcceptableError
from cleave.api.http import accepts_with, etag_matches, negotiate

OFFERED = ["application/vnd.cleave.fragments", "model/gltf-binary"]


def _request(**headers: str) -> Request:
    raw = [(k.replace("_", "-").encode(), v.encode()) for k, v in headers.items()]
    return Request({"type": "http", "method": "GET", "path": "/", "headers": raw})


@pytest.mark.parametrize(
    ("accept", "chosen"),
    [
        ("", OFFERED[0]),
        ("*/*", OFFERED[0]),
        ("model/gltf-binary", OFFERED[1]),
        ("model/*", OFFERED[1]),
        ("model/gltf-binary;q=0.5, application/vnd.cleave.fragments", OFFERED[0]),
        ("application/vnd.cleave.fragments;q=0.2, model/gltf-binary;q=0.9", OFFERED[1]),
        ("*/*;q=0.1, model/gltf-binary;q=0", OFFERED[0]),
        ("text/html, */*;q=0.8", OFFERED[0]),
    ],
)
def test_negotiate(accept: str, chosen: str) -> None:
    assert negotiate(_request(accept=accept), OFFERED) == chosen


@pytest.mark.parametrize("accept", ["text/html", "application/json", "*/*;q=0", "model/obj"])
def test_negotiate_refuses(accept: str) -> None:
    with pytest.raises(NotAcceptableError) as err:
        negotiate(_request(accept=accept), OFFERED)
    assert err.value.status == 406 and err.value.extensions["offered"] == OFFERED


def test_if_none_match() -> None:
    tag = '"pat_x.json"'
    assert etag_matches(_request(if_none_match=tag), tag)
    assert etag_matches(_request(if_none_match=f'"other", W/{tag}'), tag)
    assert etag_matches(_request(if_none_match="*"), tag)
    assert not etag_matches(_request(if_none_match='"other"'), tag)
    assert not etag_matches(_request(), tag)


@pytest.mark.parametrize(
    ("accept", "asked"),
    [
        ("model/gltf-binary; compression=meshopt", True),
        ('Model/GLTF-Binary;compression="meshopt";q=0.5', True),
        ("application/vnd.cleave.fragments, model/gltf-binary; compression = meshopt", True),
        ("model/gltf-binary", False),
        ("model/gltf-binary; compression=meshopt; q=0", False),
        ("model/gltf-binary; compression=meshopt; q=0.000", False),
        ("model/gltf-binary; compression=draco", False),
        ("model/*; compression=meshopt", False),
        ("", False),
    ],
)
def test_accepts_with_a_parameter(accept: str, asked: bool) -> None:
    request = _request(accept=accept)
    assert accepts_with(request, "model/gltf-binary", "compression=meshopt") is asked
