"""FractureRequest: one frozen, checked value; equal requests have equal JSON."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cleave.engine import FractureOptions, FractureRequest
from cleave.errors import FractureError


def test_vectors_and_numbers_are_normalised() -> None:
    a = FractureRequest(np.array([1, 2, 3]), [0, 0, -1], 1, 2, 5, FractureOptions(density=2))
    b = FractureRequest((1.0, 2.0, 3.0), (0.0, 0.0, -1.0), 1.0, 2.0, 5, FractureOptions(density=2))
    assert a == b and a.to_json() == b.to_json()
    assert a.impact == (1.0, 2.0, 3.0) and all(type(x) is float for x in a.impact)
    assert a.to_json()["options"]["density"] == 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"impact": (1.0, 2.0)}, "impact must be three finite numbers"),
        ({"impact": (1.0, math.nan, 0.0)}, "impact must be three finite numbers"),
        ({"impact": "1,2,3"}, "impact must be three finite numbers"),
        ({"impact": (True, 0.0, 0.0)}, "impact must be three finite numbers"),
        ({"direction": (0.0, math.inf, 1.0)}, "direction must be three finite numbers"),
        ({"radius": 0.0}, "radius must be a positive number"),
        ({"radius": -1.0}, "radius must be a positive number"),
        ({"scale": math.nan}, "scale must be a positive number"),
        ({"scale": "2"}, "scale must be a positive number"),
        ({"seed": -1}, "seed must be a non-negative integer"),
        ({"seed": True}, "seed must be a non-negative integer"),
        ({"seed": 1.5}, "seed must be a non-negative integer"),
        ({"options": {"density": 1}}, "options must be FractureOptions"),
    ],
)
def test_bad_requests_are_refused(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {"impact": (0.0, 0.0, 0.0), **kwargs}
    with pytest.raises(FractureError, match=match):
        FractureRequest(**args)  # type: ignore[arg-type]


def test_the_request_is_frozen() -> None:
    request = FractureRequest((0.0, 0.0, 0.0))
    with pytest.raises(AttributeError):
        request.seed = 2  # type: ignore[misc]
