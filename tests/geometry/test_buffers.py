"""The kernels' one growable buffer: room for what is asked, contents kept."""

from __future__ import annotations

import numpy as np
import pytest

from cleave_geometry.buffers import grow


@pytest.mark.parametrize("shape", [(3,), (3, 2), (3, 2, 2)])
def test_grow_keeps_rows_and_doubles(shape: tuple[int, ...]) -> None:
    a = np.arange(int(np.prod(shape)), dtype=np.int64).reshape(shape)
    assert grow(a, 3) is a  # room enough: the same array
    b = grow(a, 4)
    assert b.shape == (6, *shape[1:]) and b.dtype == a.dtype
    assert np.array_equal(b[:3], a)
    c = grow(a, 10)  # more than twice: exactly what is needed
    assert c.shape[0] == 10 and np.array_equal(c[:3], a)


def test_grow_from_empty() -> None:
    a = np.empty((0, 3), dtype=np.float64)
    assert grow(a, 5).shape == (5, 3)
