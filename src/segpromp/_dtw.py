"""Dynamic time warping distance between two trajectories, compiled with numba (cached on disk)."""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

__all__ = ["dtw_error"]

_compiled: Callable[..., Any] | None = None


def dtw_error(a: np.ndarray, b: np.ndarray) -> float:
    """Mean Euclidean distance between the points of ``a`` ``(n, D)`` and ``b`` ``(m, D)`` the DTW path matches.

    The warping path minimises the summed squared Euclidean distance (the classic
    recurrence, steps ``(1, 0)``, ``(0, 1)`` and ``(1, 1)``, no window); the error is the
    mean distance along it, so it is in the units of the coordinates and does not grow
    with the lengths. Memory ``O(n m)``: resample long trajectories first.
    """
    global _compiled
    if _compiled is None:
        _compiled = _compile()
    return float(_compiled(np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64)))


def _compile() -> Callable[..., Any]:
    import numba

    @numba.njit(cache=True, nogil=True)
    def kernel(a, b):  # type: ignore[no-untyped-def]
        n, m = a.shape[0], b.shape[0]
        cost = np.empty((n, m))
        for i in range(n):
            for j in range(m):
                d = 0.0
                for k in range(a.shape[1]):
                    diff = a[i, k] - b[j, k]
                    d += diff * diff
                if i == 0 and j == 0:
                    best = 0.0
                elif i == 0:
                    best = cost[0, j - 1]
                elif j == 0:
                    best = cost[i - 1, 0]
                else:
                    best = min(cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1])
                cost[i, j] = d + best
        # back along the path, averaging the distances it matches
        i, j = n - 1, m - 1
        total, steps = 0.0, 0
        while True:
            d = 0.0
            for k in range(a.shape[1]):
                diff = a[i, k] - b[j, k]
                d += diff * diff
            total += np.sqrt(d)
            steps += 1
            if i == 0 and j == 0:
                break
            if i == 0:
                j -= 1
            elif j == 0:
                i -= 1
            else:
                diagonal, up, left = cost[i - 1, j - 1], cost[i - 1, j], cost[i, j - 1]
                if diagonal <= up and diagonal <= left:
                    i, j = i - 1, j - 1
                elif up <= left:
                    i -= 1
                else:
                    j -= 1
        return total / steps

    return kernel
