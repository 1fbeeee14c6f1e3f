"""Triangle–triangle intersection in Numba: the exact narrow phase of self-intersections.

:func:`intersecting` keeps the candidate pairs of triangles (from the broad
phase of :func:`aseleaf.mesh.self_intersections`) that share no vertex, have
overlapping boxes and intersect (:func:`tri_tri`, touching included).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["intersecting", "tri_tri"]


@njit(cache=True)
def intersecting(tri_f33, base_f3, off_f3, ab, nf, shift_3):  # pragma: no cover - numba
    """The candidate pairs of triangles that share no vertex and intersect.

    Parameters
    ----------
    tri_f33 : numpy.ndarray
        Triangle corners (F, 3, 3), float64.
    base_f3 : numpy.ndarray
        int64 (F, 3): each corner's vertex with an x-periodic seam identified
        (column nx read as column 0).
    off_f3 : numpy.ndarray
        int64 (F, 3): each corner's period offset (1 for column nx, else 0).
    ab : numpy.ndarray
        int64 candidate pairs (P, 2), a < b, indices into the faces (0..nf − 1)
        and their copies moved by ``shift_3`` (nf..2nf − 1); pairs with both
        moved are skipped.
    nf : int
        The number of faces F.
    shift_3 : numpy.ndarray
        float64 (3,): the period ``cell[0]`` (zeros when not periodic).

    Returns
    -------
    numpy.ndarray
        int64 (M, 3): (f1, f2, s) for each pair kept, s = 1 when the second
        triangle is the moved copy; kept when they share no vertex, their boxes
        overlap and :func:`tri_tri` finds they intersect.
    """
    out = np.empty((len(ab), 3), dtype=np.int64)
    q = np.empty((3, 3))
    m = 0
    for p in range(len(ab)):
        if ab[p, 0] >= nf:  # both moved: a copy of a pair between the originals
            continue
        f1, s = ab[p, 0], 1 if ab[p, 1] >= nf else 0
        f2 = ab[p, 1] - s * nf
        shared = False
        for a in range(3):
            for b in range(3):
                if base_f3[f1, a] == base_f3[f2, b] and off_f3[f1, a] == off_f3[f2, b] + s:
                    shared = True
        if shared:
            continue
        apart = False
        for c in range(3):
            for a in range(3):
                q[a, c] = tri_f33[f2, a, c] + s * shift_3[c]
            lo = min(tri_f33[f1, 0, c], tri_f33[f1, 1, c], tri_f33[f1, 2, c])
            hi = max(tri_f33[f1, 0, c], tri_f33[f1, 1, c], tri_f33[f1, 2, c])
            if min(q[0, c], q[1, c], q[2, c]) > hi or max(q[0, c], q[1, c], q[2, c]) < lo:
                apart = True
        if not apart and tri_tri(tri_f33[f1], q):
            out[m, 0], out[m, 1], out[m, 2] = f1, f2, s
            m += 1
    return out[:m].copy()


@njit(cache=True)
def _sub(a, b):  # pragma: no cover - numba
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@njit(cache=True)
def _cross(u, v):  # pragma: no cover - numba
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


@njit(cache=True)
def _dot(u, v):  # pragma: no cover - numba
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@njit(cache=True)
def _side(n, o, t, eps):  # pragma: no cover - numba
    """+1 / −1 if every corner of t is above / below the plane (n, o), else 0."""
    d0, d1, d2 = _dot(n, _sub(t[0], o)), _dot(n, _sub(t[1], o)), _dot(n, _sub(t[2], o))
    if d0 > eps and d1 > eps and d2 > eps:
        return 1
    if d0 < -eps and d1 < -eps and d2 < -eps:
        return -1
    if abs(d0) <= eps and abs(d1) <= eps and abs(d2) <= eps:
        return 2  # coplanar
    return 0


@njit(cache=True)
def tri_tri(p, q):  # pragma: no cover - numba
    """Whether two triangles intersect, touching included.

    Not coplanar: some edge of one crosses the other (:func:`_segment_hits`),
    since the ends of their common segment lie on edges. Coplanar (within
    1e-12 of the size): a 2-D test in the plane, edges crossing or a corner inside.

    Parameters
    ----------
    p, q : numpy.ndarray
        float64 (3, 3): the corners of each triangle, one per row.

    Returns
    -------
    bool
        True when they meet.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    >>> bool(tri_tri(p, np.array([[0.2, 0.2, -1], [0.2, 0.2, 1], [2, 2, 0]])))
    True
    >>> bool(tri_tri(p, p + [0, 0, 1]))
    False
    """
    n = _cross(_sub(p[1], p[0]), _sub(p[2], p[0]))
    m = _cross(_sub(q[1], q[0]), _sub(q[2], q[0]))
    scale = max(np.abs(p).max(), np.abs(q).max(), 1.0)
    eps = 1e-12 * scale * scale * scale
    side = _side(n, p[0], q, eps)
    if side == 1 or side == -1:
        return False
    if side == 2:
        return _coplanar(p, q, n)
    if abs(_side(m, q[0], p, eps)) == 1:
        return False
    for k in range(3):
        if _segment_hits(p[k], p[(k + 1) % 3], q) or _segment_hits(q[k], q[(k + 1) % 3], p):
            return True
    return False


@njit(cache=True)
def _segment_hits(a, b, t):  # pragma: no cover - numba
    """Whether segment a–b meets triangle t (Möller–Trumbore, ends and edges included)."""
    d = _sub(b, a)
    e1, e2 = _sub(t[1], t[0]), _sub(t[2], t[0])
    h = _cross(d, e2)
    det = _dot(e1, h)
    if abs(det) < 1e-300:
        return False
    s = _sub(a, t[0])
    u = _dot(s, h) / det
    if u < 0.0 or u > 1.0:
        return False
    qv = _cross(s, e1)
    v = _dot(d, qv) / det
    if v < 0.0 or u + v > 1.0:
        return False
    w = _dot(e2, qv) / det
    return 0.0 <= w <= 1.0


@njit(cache=True)
def _coplanar(p, q, n):  # pragma: no cover - numba
    """Coplanar triangles overlap: projected on the plane most nearly normal to n."""
    k = 0 if abs(n[0]) >= max(abs(n[1]), abs(n[2])) else (1 if abs(n[1]) >= abs(n[2]) else 2)
    i, j = (k + 1) % 3, (k + 2) % 3
    for a in range(3):
        for b in range(3):
            if _segments_cross(p[a, i], p[a, j], p[(a + 1) % 3, i], p[(a + 1) % 3, j],
                               q[b, i], q[b, j], q[(b + 1) % 3, i], q[(b + 1) % 3, j]):
                return True
    return _inside2(p[0, i], p[0, j], q, i, j) or _inside2(q[0, i], q[0, j], p, i, j)


@njit(cache=True)
def _cross2(ax, ay, bx, by, cx, cy):  # pragma: no cover - numba
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):  # pragma: no cover - numba
    """Whether 2-D segments a–b and c–d meet (collinear overlaps aside)."""
    d1, d2 = _cross2(cx, cy, dx, dy, ax, ay), _cross2(cx, cy, dx, dy, bx, by)
    d3, d4 = _cross2(ax, ay, bx, by, cx, cy), _cross2(ax, ay, bx, by, dx, dy)
    return d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and not (d1 == 0.0 and d2 == 0.0)


@njit(cache=True)
def _inside2(x, y, t, i, j):  # pragma: no cover - numba
    """Whether the 2-D point (x, y) lies in triangle t projected on axes i, j."""
    s0 = _cross2(t[0, i], t[0, j], t[1, i], t[1, j], x, y)
    s1 = _cross2(t[1, i], t[1, j], t[2, i], t[2, j], x, y)
    s2 = _cross2(t[2, i], t[2, j], t[0, i], t[0, j], x, y)
    return (s0 >= 0 and s1 >= 0 and s2 >= 0) or (s0 <= 0 and s1 <= 0 and s2 <= 0)
