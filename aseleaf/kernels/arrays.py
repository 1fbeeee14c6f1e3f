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
    """``np.allclose(a, b, rtol=0, atol=tol)`` for 1-D float arrays, in one pass.

    Parameters
    ----------
    a, b : numpy.ndarray
        1-D float arrays of the same length.
    tol : float
        The absolute tolerance.

    Returns
    -------
    bool
        True when every pair is equal or ``|a − b| ≤ tol`` (so equal infinities
        match; a NaN never does).

    Examples
    --------
    >>> import numpy as np
    >>> close(np.array([1.0, 2.0]), np.array([1.0, 2.0 + 1e-9]), 1e-8)
    True
    >>> close(np.array([1.0, 2.0]), np.array([1.0, 2.1]), 1e-8)
    False
    """
    for i in range(len(a)):
        x, y = a[i], b[i]
        if not (x == y or abs(x - y) <= tol):
            return False
    return True


@njit(cache=True, fastmath=True)
def max_norm2(v):  # pragma: no cover - numba
    """The largest squared row norm of a flat array read as (n/3, 3).

    One pass, no temporaries: ``max_i |v_i|²``, the force measure of the
    optimizers (fmax² on the flat forces).

    Parameters
    ----------
    v : numpy.ndarray
        1-D float array of length 3N (for instance ``forces.ravel()``).

    Returns
    -------
    float
        ``max_i (v[3i]² + v[3i+1]² + v[3i+2]²)``, 0.0 for an empty array.

    Examples
    --------
    >>> import numpy as np
    >>> max_norm2(np.array([3.0, 4.0, 0.0, 1.0, 0.0, 0.0]))
    25.0
    """
    big = 0.0
    for t in range(0, len(v) - 2, 3):
        r2 = v[t] * v[t] + v[t + 1] * v[t + 1] + v[t + 2] * v[t + 2]
        big = r2 if r2 > big else big
    return big
