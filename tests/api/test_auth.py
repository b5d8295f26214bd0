"""The API-key check (``cleave.api.auth``) and where it runs: before the body is read."""

from __future__ import annotations

import pytest

from cleave.api.auth import WRITE_METHODS, credential_problem
from tests.api.conftest import AppClient, assert_problem


@pytest.mark.parametrize(
    ("authorization", "x_api_key", "ok"),
    [
        ("Bearer s3cret", None, True),
        ("bearer  s3cret ", None, True),
        (None, "s3cret", True),
        ("Bearer s3cret", "s3cret", True),
        (None, None, False),
        ("Bearer wrong", None, False),
        ("Basic czNjcmV0Og==", None, False),
        ("s3cret", None, False),
        ("Bearer s3cret", "wrong", False),  # a wrong one is never outvoted
        (None, "s3cr\u00e9t", False),
        (None, "", False),
    ],
)
def test_credentials(authorization: str | None, x_api_key: str | None, ok: bool) -> None:
    problem = credential_problem(authorization, x_api_key, "s3cret")
    assert (problem is None) == ok
    if problem is not None:
        assert problem.status == 401 and problem.headers["WWW-Authenticate"].startswith("Bearer")


def test_every_write_method_is_guarded() -> None:
    assert {"POST", "PUT", "PATCH", "DELETE"} <= WRITE_METHODS
    assert not {"GET", "HEAD", "OPTIONS"} & WRITE_METHODS


def test_the_key_is_checked_before_the_body(make_client: AppClient) -> None:
    c = make_client(api_key="s3cret")
    # Malformed JSON, a wrong media type, an unknown route: without the key, all are 401.
    for method, path, headers in [
        ("POST", "/v1/patterns", {"content-type": "application/json"}),
        ("POST", "/v1/meshes/sample/fracture", {"content-type": "text/plain"}),
        ("POST", "/v1/meshes/sample/swap", {"content-type": "application/json"}),
        ("PATCH", "/v1/nowhere", {}),
    ]:
        r = c.request(method, path, content=b"{not json", headers=headers)
        assert_problem(r, 401, "unauthorized", "API key")
    r = c.post(
        "/v1/patterns",
        content=b"{not json",
        headers={"content-type": "application/json", "x-api-key": "s3cret"},
    )
    assert_problem(r, 400, "bad-request")
    assert c.get("/healthz").status_code == 200  # reads stay open
