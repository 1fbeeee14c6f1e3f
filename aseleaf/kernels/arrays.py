"""One-pass array helpers in Numba: a tolerance comparison and the largest row norm.

Both read their arrays once and allocate nothing: the calculator's state check
(:func:`close`) and every optimizer's force measure (:func:`max_norm2`) run on
each step over all 3N coordinates.
"""

from __future__ import annotations

from numba import njit

__all__ = ["close", "max_norm2"]


@njit(cache=True)
def close(a, b, tol):  # pragma: no cover - numba
    """np.allclose(a, b, rtol=0, atol=tol) for 1-D float arrays: each equal or |a − b| ≤ tol."""
    for i in range(len(a)):
        x, y = a[i], b[i]
        if not (x == y or abs(x - y) <= tol):
            return False
    return True


@njit(cache=True, fastmath=True)
def max_norm2(v):  # pragma: no cover - numba
    """max_i |v_i|² over the rows of a flat array read as (n/3, 3): one pass, no temporaries."""
    big = 0.0
    for t in range(0, len(v) - 2, 3):
        r2 = v[t] * v[t] + v[t + 1] * v[t + 1] + v[t + 2] * v[t + 2]
        big = r2 if r2 > big else big
    return big
