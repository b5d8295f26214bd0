"""Numba kernel: merge triangle corners with equal position index and attribute bits."""

from __future__ import annotations

from typing import Any

import numba as nb
import numpy as np


@nb.njit(cache=True)
def dedupe(pidx: np.ndarray, bits: np.ndarray) -> Any:
    """``(first, corner_vertex)``: the first corner of every distinct (pidx, bits) row, in
    order of first appearance, and each corner's vertex number."""
    n = pidx.shape[0]
    size = 1
    while size < 2 * n + 2:
        size *= 2
    table = np.full(size, -1, dtype=np.int64)
    first = np.empty(n, dtype=np.int64)
    vert = np.empty(n, dtype=np.int64)
    count = 0
    w = bits.shape[1]
    for i in range(n):
        h = np.uint64(pidx[i]) * np.uint64(0x9E3779B97F4A7C15)
        for j in range(w):
            h = (h ^ np.uint64(bits[i, j])) * np.uint64(0x100000001B3)
        slot = np.int64(h & np.uint64(size - 1))
        while True:
            e = table[slot]
            if e < 0:
                table[slot] = count
                first[count] = i
                vert[i] = count
                count += 1
                break
            f = first[e]
            same = pidx[f] == pidx[i]
            if same:
                for j in range(w):
                    if bits[f, j] != bits[i, j]:
                        same = False
                        break
            if same:
                vert[i] = e
                break
            slot = (slot + 1) & (size - 1)
    return first[:count], vert
