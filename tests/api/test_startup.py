"""What the service's start-up leaves behind."""

from __future__ import annotations

import gc

import pytest

from tests.api.conftest import AppClient


@pytest.mark.usefixtures("unfrozen")
def test_the_service_freezes_its_heap_after_start_up(make_client: AppClient) -> None:
    assert gc.get_freeze_count() == 0
    client = make_client()
    assert client.get("/healthz").status_code == 200
    assert gc.get_freeze_count() > 0
