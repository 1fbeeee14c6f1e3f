"""The lattice's grid: atom and bond indices as arithmetic, no index arrays (Sec. III).

Atoms are ordered (layer k, row r, column c), n = (k·ny + r)·nx + c, so every
bond is a fixed offset in that grid that depends only on the parities of the
row and the layer. From atom (k, r, c), with p = r mod 2 and s = −1 for an
even layer, +1 for an odd one, the six *forward* bonds d = 0…5 go to

====  ==================  ===========================================
d     partner             bond
====  ==================  ===========================================
0     (k, r, c+1)         in-layer, along x
1     (k, r+1, c+p−1)     in-layer, to the next row
2     (k, r+1, c+p)       in-layer, to the next row
3     (k+1, r, c)         to the layer above
4     (k+1, r+s, c+p−1)   to the layer above
5     (k+1, r+s, c+p)     to the layer above
====  ==================  ===========================================

(:func:`forward`). A column c + o outside 0…nx−1 wraps with shift ±1 when the
sheet is periodic in x and is no bond otherwise. Every atom has at most 12
neighbours: its own forward bonds and the forward bonds of others that end
on it (:func:`neighbour`).

Rest lengths r_b² of Eq. `energy2` come as one flat table ``rest``
(:class:`aseleaf.lattice.Lattice`): the in-layer bonds (layers, ny, 3), then
the bonds to the layer above (layers − 1, ny, 3), each entry ``width`` long.
``width`` is 1 when the metric depends on y alone (one value per layer, row
and direction) and nx + 2 when it depends on x (the bond from column c at
index c + 1, ghost columns 0 and nx + 1 holding the wrapped neighbours'
values); :func:`rest_index` finds an entry.

The lattice's bond arrays and material positions are filled from this
arithmetic (:func:`bond_count`, :func:`fill_bonds`, :func:`fill_positions`,
:func:`forward_grid`), and :func:`unwrap` moves atoms by whole periods along
a tree of bonds of the grid.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["forward", "bond_count", "rest_index", "fill_bonds", "forward_grid",
           "fill_positions", "neighbour", "unwrap"]


@njit(cache=True)
def forward(k, r, d, ny, layers):  # pragma: no cover - numba
    """The partner of forward bond d from row (k, r), as in the module's table.

    Parameters
    ----------
    k, r : int
        Layer and row of the atom.
    d : int
        Forward bond 0…5.
    ny, layers : int
        Rows and layers of the sheet.

    Returns
    -------
    tuple of int
        (k2, r2, o): the partner of atom (k, r, c) is (k2, r2, c + o);
        k2 = −1 when there is no such bond (off the last row or layer).

    Examples
    --------
    >>> forward(0, 0, 0, 4, 2), forward(0, 1, 2, 4, 2), forward(1, 0, 3, 4, 2)
    ((0, 0, 1), (0, 2, 1), (-1, 0, 0))
    """
    p = r & 1
    s = -1 if (k & 1) == 0 else 1
    if d == 0:
        return k, r, 1
    if d <= 2:
        if r + 1 >= ny:
            return -1, 0, 0
        return k, r + 1, p - 2 + d
    if k + 1 >= layers:
        return -1, 0, 0
    if d == 3:
        return k + 1, r, 0
    if r + s < 0 or r + s >= ny:
        return -1, 0, 0
    return k + 1, r + s, p - 5 + d


@njit(cache=True)
def bond_count(nx, ny, layers, periodic):  # pragma: no cover - numba
    """The number of bonds of the grid, each counted once.

    Parameters
    ----------
    nx, ny, layers : int
        Columns, rows and layers.
    periodic : bool
        Whether the sheet is periodic in x (every column has all its bonds).

    Returns
    -------
    int
        The number of bonds B, the length of the arrays :func:`fill_bonds` fills.

    Examples
    --------
    >>> bond_count(12, 4, 2, False), bond_count(12, 4, 2, True)
    (343, 360)
    """
    n = 0
    for k in range(layers):
        for r in range(ny):
            for d in range(6):
                k2, r2, o = forward(k, r, d, ny, layers)
                if k2 >= 0:
                    n += nx if periodic else nx - abs(o)
    return n


@njit(cache=True)
def rest_index(tab, kt, rt, dt, ny, layers, width):  # pragma: no cover - numba
    """Where forward bond dt of row (kt, rt) starts in the flat rest table.

    Parameters
    ----------
    tab : int
        0 for the in-layer bonds (d = dt), 1 for those to the layer above
        (d = 3 + dt).
    kt, rt : int
        Layer and row.
    dt : int
        Direction 0…2 within the table.
    ny, layers : int
        Rows and layers.
    width : int
        Entries per (layer, row, direction): 1 for a metric of y alone, nx + 2
        for one of x (see the module docstring).

    Returns
    -------
    int
        The index of the entry's first value in ``rest``.

    Examples
    --------
    >>> rest_index(0, 0, 1, 2, 4, 2, 1), rest_index(1, 0, 0, 0, 4, 2, 1)
    (5, 24)
    """
    base = 0 if tab == 0 else layers * ny * 3 * width
    return base + ((kt * ny + rt) * 3 + dt) * width


@njit(cache=True)
def fill_bonds(nx, ny, layers, periodic, rest, width, i_b, j_b, shift_b,
               rest2_b):  # pragma: no cover - numba
    """The bonds row by row, direction by direction, i < j: fills each output not empty.

    The columns whose partner is in range are a plain (vectorised) run; the
    one that wraps (periodic) or falls off (free) is handled apart. Only the
    x-bond across the seam runs backwards in index and is turned round.

    Parameters
    ----------
    nx, ny, layers : int
        Columns, rows and layers.
    periodic : bool
        Whether the sheet is periodic in x.
    rest : numpy.ndarray
        The flat table of squared rest lengths r_b² (a², Eq. `energy2`), laid
        out as in the module docstring.
    width : int
        Entries of ``rest`` per (layer, row, direction): 1 or nx + 2.
    i_b, j_b : numpy.ndarray
        int arrays (B,) to fill with the bonds' atoms, i < j; or empty
        (size 0) to skip.
    shift_b : numpy.ndarray
        int array (B,) to fill with each bond's period shift (−1, 0, +1: j is
        taken ``shift·cell[0]`` on), or empty.
    rest2_b : numpy.ndarray
        float array (B,) to fill with r_b², or empty.

    Returns
    -------
    int
        The number of bonds B written (:func:`bond_count`).

    Examples
    --------
    >>> import numpy as np
    >>> i_b, j_b = np.empty(343, np.int64), np.empty(343, np.int64)
    >>> empty = np.empty(0)
    >>> fill_bonds(12, 4, 2, False, np.ones(36), 1, i_b, j_b, np.empty(0, np.int64), empty)
    343
    >>> bool((i_b < j_b).all())
    True
    """
    b = 0
    for k in range(layers):
        for r in range(ny):
            for d in range(6):
                k2, r2, o = forward(k, r, d, ny, layers)
                if k2 < 0:
                    continue
                at = rest_index(0 if d < 3 else 1, k, r, d % 3, ny, layers, width)
                i0, j0 = (k * ny + r) * nx, (k2 * ny + r2) * nx
                lo, hi = max(0, -o), nx - max(0, o)  # columns with the partner in range
                if periodic and o < 0:  # column 0 wraps to nx − 1: i < j already
                    _put(i_b, j_b, shift_b, rest2_b, b, i0, j0 + nx - 1, -1,
                         rest[at] if width == 1 else rest[at + 1])
                    b += 1
                n = hi - lo
                for q in range(n):
                    c = lo + q
                    if i_b.size > 0:
                        i_b[b + q] = i0 + c
                    if j_b.size > 0:
                        j_b[b + q] = j0 + c + o
                    if shift_b.size > 0:
                        shift_b[b + q] = 0
                    if rest2_b.size > 0:
                        rest2_b[b + q] = rest[at] if width == 1 else rest[at + 1 + c]
                b += n
                if periodic and o > 0:  # column nx − 1 wraps to 0
                    c = nx - 1
                    i, j = i0 + c, j0
                    r2b = rest[at] if width == 1 else rest[at + 1 + c]
                    if j < i:  # the x-bond across the seam: (r, 0)–(r, nx − 1), shift −1
                        _put(i_b, j_b, shift_b, rest2_b, b, j, i, -1, r2b)
                    else:
                        _put(i_b, j_b, shift_b, rest2_b, b, i, j, 1, r2b)
                    b += 1
    return b


@njit(cache=True)
def _put(i_b, j_b, shift_b, rest2_b, b, i, j, s, r2b):  # pragma: no cover - numba
    if i_b.size > 0:
        i_b[b] = i
    if j_b.size > 0:
        j_b[b] = j
    if shift_b.size > 0:
        shift_b[b] = s
    if rest2_b.size > 0:
        rest2_b[b] = r2b


@njit(cache=True)
def forward_grid(ny, layers, out):  # pragma: no cover - numba
    """The table of :func:`forward` for every layer, row and direction.

    Parameters
    ----------
    ny, layers : int
        Rows and layers.
    out : numpy.ndarray
        int array (layers, ny, 6, 3), filled in place: ``out[k, r, d]`` =
        (k2, r2, o) of :func:`forward`.
    """
    for k in range(layers):
        for r in range(ny):
            for d in range(6):
                out[k, r, d, 0], out[k, r, d, 1], out[k, r, d, 2] = forward(k, r, d, ny, layers)


@njit(cache=True)
def fill_positions(nx, ny, layers, y_kr, z_k, a, X):  # pragma: no cover - numba
    """Material positions X_i = a·(c + (r mod 2)/2, y_kr[k, r], z_k[k]), ordered k, r, c.

    Parameters
    ----------
    nx, ny, layers : int
        Columns, rows and layers.
    y_kr : numpy.ndarray
        float (layers, ny): each row's material y, in units of a.
    z_k : numpy.ndarray
        float (layers,): each layer's material z, in units of a.
    a : float
        The lattice spacing.
    X : numpy.ndarray
        float (N, 3), N = nx·ny·layers, filled in place with the material
        positions (absolute lengths: the unit-spacing grid times ``a``).
    """
    n = 0
    for k in range(layers):
        for r in range(ny):
            x0, y, z = 0.5 * (r % 2), y_kr[k, r] * a, z_k[k] * a
            for c in range(nx):
                X[n, 0] = (c + x0) * a
                X[n, 1] = y
                X[n, 2] = z
                n += 1


@njit(cache=True)
def neighbour(k, r, t, ny, layers):  # pragma: no cover - numba
    """Neighbour t = 0…11 of row (k, r): (k2, r2, o, tab, kt, rt, dt, ot); k2 = −1: none.

    The partner is (k2, r2, c + o); its bond is the forward bond dt of row
    (kt, rt) from column c + ot, in-layer (tab 0, d = dt) or not (tab 1, d = 3 + dt).

    Parameters
    ----------
    k, r : int
        Layer and row of the atom.
    t : int
        Neighbour 0…11: 0–1 along x, 2–3 the next row, 4–5 the row before,
        6–8 the layer above, 9–11 the layer below.
    ny, layers : int
        Rows and layers.

    Returns
    -------
    tuple of int
        (k2, r2, o, tab, kt, rt, dt, ot); k2 = −1 when there is no such
        neighbour.

    Examples
    --------
    >>> neighbour(0, 0, 1, 4, 2)
    (0, 0, -1, 0, 0, 0, 0, -1)
    >>> neighbour(0, 0, 9, 4, 2)[0]
    -1
    """
    p = r & 1
    s = -1 if (k & 1) == 0 else 1
    none = (-1, 0, 0, 0, 0, 0, 0, 0)
    if t == 0:
        return k, r, 1, 0, k, r, 0, 0
    if t == 1:
        return k, r, -1, 0, k, r, 0, -1
    if t <= 3:
        if r + 1 >= ny:
            return none
        return k, r + 1, p - 3 + t, 0, k, r, t - 1, 0
    if t <= 5:
        if r < 1:
            return none
        return k, r - 1, p - 5 + t, 0, k, r - 1, 6 - t, p - 5 + t
    if t <= 8:
        if k + 1 >= layers:
            return none
        if t == 6:
            return k + 1, r, 0, 1, k, r, 0, 0
        if r + s < 0 or r + s >= ny:
            return none
        return k + 1, r + s, p - 8 + t, 1, k, r, t - 6, 0
    if k < 1:
        return none
    if t == 9:
        return k - 1, r, 0, 1, k - 1, r, 0, 0
    if r + s < 0 or r + s >= ny:
        return none
    return k - 1, r + s, p - 11 + t, 1, k - 1, r + s, 12 - t, p - 11 + t


@njit(cache=True)
def unwrap(pos, cellx, nx, ny, layers, out):  # pragma: no cover - numba
    """Positions moved by whole periods so that each atom is the nearest image of its parent.

    The parents form a tree of bonds that never cross the seam: (k, r, c−1) for
    c > 0, (k, r−1, 0) for the row starts, (k−1, 0, 0) for the layer starts.

    Parameters
    ----------
    pos : numpy.ndarray
        float (N, 3) positions, ordered k, r, c.
    cellx : numpy.ndarray
        float (3,): the period vector ``cell[0]``.
    nx, ny, layers : int
        Columns, rows and layers.
    out : numpy.ndarray
        float (N, 3), filled in place: ``pos[n] − w·cellx`` with the integer w
        that brings atom n nearest its parent's new position (atom 0 stays).
    """
    cc = cellx[0] * cellx[0] + cellx[1] * cellx[1] + cellx[2] * cellx[2]
    for k in range(layers):
        for r in range(ny):
            for c in range(nx):
                n = (k * ny + r) * nx + c
                if c > 0:
                    m = n - 1
                elif r > 0:
                    m = n - nx
                elif k > 0:
                    m = n - nx * ny
                else:
                    m = n
                w = 0.0
                if m != n:
                    w = np.round(((pos[n, 0] - out[m, 0]) * cellx[0]
                                  + (pos[n, 1] - out[m, 1]) * cellx[1]
                                  + (pos[n, 2] - out[m, 2]) * cellx[2]) / cc)
                for a in range(3):
                    out[n, a] = pos[n, a] - w * cellx[a]
