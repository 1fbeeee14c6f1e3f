"""The far-pair search: atoms close in space and far apart at rest, found by blocks and cells.

A pair is *far* when its rest distance D² = Δ·ḡ·Δ exceeds the exclusion m,
with Δ the material vector (the nearest material image on a cylinder; the
image that matches the deformed one on an x-periodic strip) and ḡ the mean of
the metric at the two atoms (g_zz = 1). Bonded and nearby atoms are never far.
The rest distance, not the bare material distance, is what matters: on the far
side of Fig. `Membrane_setup` √g_xx = 0.08, so atoms 12 a apart in the
material are 1 a apart at rest.

:func:`far_pairs` finds the far pairs closer than a cutoff in space, in O(N).
Runs of columns of one row, all layers, make the *blocks* of the lattice
(:func:`lattice_blocks`), each of rest diameter below (exclusion − cutoff)/2;
the blocks go into a cell list kept in a hash table (any shape, however spread
out), and pairs of neighbouring blocks whose boxes are apart, or all of whose
atom pairs are near at rest, are skipped whole, so atoms are looked at only
where the sheet comes back on itself. Periodic strips are searched in the
frame of cell[0], each block folded into one period whole, so any period
works.

Material x comes in three modes: free ends (:data:`FREE`), periodic with a
cell (:data:`CELL`, image n in space is image n in material) and a closed
cylinder (:data:`CLOSED`, the nearest material image).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numba import njit, uint64

from ..kernels.grid import unwrap
from ..lattice import SheetSpec

__all__ = ["FREE", "CELL", "CLOSED", "Searched", "far_pairs", "lattice_blocks"]

FREE, CELL, CLOSED = 0, 1, 2  # material x: free ends, periodic with a cell, a closed cylinder


class Searched(Protocol):
    """What :func:`far_pairs` reads of a sheet: a :class:`aseleaf.contact.Contact`.

    Attributes
    ----------
    spec : aseleaf.lattice.SheetSpec
        The sheet.
    mode : int
        Material x without a cell: :data:`FREE` or :data:`CLOSED`.
    """

    spec: SheetSpec
    mode: int

    def blocks(self, cutoff: float, exclusion: float) -> tuple[np.ndarray, ...]:
        """(order, start, rest, X_t, g_t) of :func:`lattice_blocks` for this search."""


def far_pairs(model: Searched, pos_i3: np.ndarray, cellx_3: np.ndarray, cutoff: float,
              exclusion: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every pair (i, j, n) closer than ``cutoff`` in space, farther than ``exclusion`` at rest.

    Counted once: i < j, or i = j with n > 0 (an atom and its own image).
    ``n`` is the image of j across cell[0] for these positions, unwrapped or not.
    The search goes by blocks of the lattice (:meth:`aseleaf.contact.Contact.blocks`):
    a pair of blocks farther apart in space than ``cutoff``, or all of whose
    atom pairs are nearer than ``exclusion`` at rest, is skipped whole.

    Parameters
    ----------
    model : Searched
        The sheet's material data (a :class:`aseleaf.contact.Contact`).
    pos_i3 : numpy.ndarray
        Positions (N, 3), units of a.
    cellx_3 : numpy.ndarray
        The period ``cell[0]`` (3,); zeros for a free strip or a cylinder
        (then ``model.mode`` decides material x).
    cutoff : float
        The distance in space below which a pair is kept.
    exclusion : float
        The rest distance D above which a pair is far (the blocks' rest
        diameter is kept below (exclusion − cutoff)/2).

    Returns
    -------
    i_p, j_p, n_p : numpy.ndarray
        int64 (P,) each: the pairs' atoms and the image of j.

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> from aseleaf.contact import Contact, resolve
    >>> from aseleaf.lattice import SheetSpec
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> p = atoms.calc.parameters
    >>> model = Contact(SheetSpec(**p["sheet"]), p["metric"], resolve(True))
    >>> i_p, j_p, n_p = far_pairs(model, atoms.positions, np.zeros(3), 1.5, 4.0)
    >>> len(i_p)  # a flat sheet: nothing close in space is far at rest
    0
    """
    s = model.spec
    cellx_3 = np.asarray(cellx_3, dtype=np.float64)
    lam = float(np.sqrt(cellx_3 @ cellx_3))
    mode = CELL if lam > 0 else model.mode
    order, start, rest, X_t, g_t = model.blocks(cutoff, exclusion)
    if mode == CELL:
        P = np.empty_like(pos_i3)  # one continuous sheet: image n in space is image n in material
        unwrap(pos_i3, cellx_3, s.nx, s.ny, s.layers, P)
        w_i = np.rint((pos_i3 - P) @ cellx_3 / lam**2).astype(np.int64)
        frame = _frame(cellx_3 / lam)
    else:
        P, w_i, frame = np.ascontiguousarray(pos_i3, dtype=np.float64), None, np.eye(3)
    q_t, fold_t, fold_b, box = _fold(P, cellx_3, lam, frame, order, start, mode == CELL)
    shift_t = fold_t if w_i is None else fold_t + w_i[order]
    half = 0.5 * (box[:, 3:] - box[:, :3])
    reach_3 = cutoff + 2.0 * (half.max(axis=0) if len(half) else np.zeros(3))  # per axis
    cell_b3, dims, width = _cells(0.5 * (box[:, 3:] + box[:, :3]), lam, reach_3, mode == CELL)
    border, bstart, table_key, table_cell = _hash_cells(_keys(cell_b3, dims))
    cut2, m2 = cutoff * cutoff, exclusion * exclusion
    blocks = _block_pairs(s.material_length, mode, cut2, m2, lam, box, rest, fold_b, cell_b3, dims,
                          int(np.ceil(reach_3[0] / width)), border, bstart, table_key, table_cell)
    return _atom_pairs(blocks, q_t, shift_t, fold_t, fold_b, X_t, g_t, s.material_length, mode,
                       cut2, m2, lam, order, start, box, rest)


def lattice_blocks(spec: SheetSpec, X_i3: np.ndarray, g_i3: np.ndarray,
                   diameter: float) -> tuple[np.ndarray, ...]:
    """The blocks of :meth:`aseleaf.contact.Contact.blocks`: runs of columns of rest
    diameter ≲ ``diameter``.

    Parameters
    ----------
    spec : aseleaf.lattice.SheetSpec
        The sheet.
    X_i3 : numpy.ndarray
        Material positions (N, 3), ordered (layer, row, column).
    g_i3 : numpy.ndarray
        The metric (g_xx, g_xy, g_yy) at each atom, (N, 3).
    diameter : float
        The largest rest diameter of a block (a run is at least one column).

    Returns
    -------
    order : numpy.ndarray
        int64 (N,): the atoms, block by block (slots t).
    start : numpy.ndarray
        int64 (nb + 1,): block b is slots start[b]:start[b + 1].
    rest : numpy.ndarray
        float (nb, 9): each block's material x, y, z ranges (lo, hi) and max
        g_xx, ``|g_xy|``, g_yy.
    X_t, g_t : numpy.ndarray
        ``X_i3[order]`` and ``g_i3[order]``, contiguous.

    Examples
    --------
    >>> import aseleaf
    >>> from aseleaf.contact import Contact, resolve
    >>> from aseleaf.lattice import SheetSpec
    >>> p = aseleaf.strip(12, 4, "1").calc.parameters
    >>> model = Contact(SheetSpec(**p["sheet"]), p["metric"], resolve(True))
    >>> order, start, rest, X_t, g_t = lattice_blocks(model.spec, model.material_i3,
    ...                                               model.g_i3, 3.0)
    >>> len(start) - 1, rest.shape  # runs of 3 columns: 4 per row, 4 rows
    (16, (16, 9))
    """
    nl, ny, nx = spec.layers, spec.ny, spec.nx
    sx_r = np.sqrt(g_i3[:, 0].reshape(nl, ny, nx).max(axis=(0, 2))) * spec.a  # x spacing at rest
    y_kr = X_i3[:, 1].reshape(nl, ny, nx)[:, :, 0]
    across2_r = np.ptp(y_kr, axis=0) ** 2 + np.ptp(X_i3[:, 2]) ** 2  # one column's y, z extent
    room_r = np.sqrt(np.maximum(diameter**2 - across2_r, 0.0))
    run_r = np.clip(1 + np.floor(room_r / sx_r), 1, nx).astype(np.int64)
    first_r = np.concatenate([[0], np.cumsum(-(-nx // run_r))])
    block_rc = first_r[:-1, None] + np.arange(nx)[None, :] // run_r[:, None]
    block_i = np.tile(block_rc.ravel(), nl)
    order = np.argsort(block_i, kind="stable")
    start = np.concatenate([[0], np.cumsum(np.bincount(block_i, minlength=first_r[-1]))])
    cols = [X_i3[order, 0], X_i3[order, 1], X_i3[order, 2]]
    lo = [np.minimum.reduceat(c, start[:-1]) for c in cols]
    hi = [np.maximum.reduceat(c, start[:-1]) for c in cols]
    gmax = [np.maximum.reduceat(np.abs(g_i3[order, a]), start[:-1]) for a in range(3)]
    rest = np.column_stack([lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], *gmax])
    return (order.astype(np.int64), start.astype(np.int64), np.ascontiguousarray(rest),
            np.ascontiguousarray(X_i3[order]), np.ascontiguousarray(g_i3[order]))


def _frame(e1: np.ndarray) -> np.ndarray:
    """An orthonormal frame (columns e1, e2, e3) whose first axis is e1."""
    t = np.eye(3)[int(np.argmin(np.abs(e1)))]
    e2 = np.cross(e1, t)
    e2 /= np.linalg.norm(e2)
    return np.ascontiguousarray(np.column_stack([e1, e2, np.cross(e1, e2)]))


@njit(cache=True)
def _cells(q, lam, cutoff, periodic):  # pragma: no cover - numba
    """Cell coordinates (N, 3) of q, grid dims (3,) and the x cell width.

    Cells are ≥ cutoff[a] wide along axis a; periodic: q[:, 0] ∈ [0, λ) in
    ⌊λ/cutoff[0]⌋ (≥ 1) cells.
    """
    n = len(q)
    lo, hi = np.empty(3), np.empty(3)
    for a in range(3):
        lo[a], hi[a] = q[:, a].min(), q[:, a].max()
    dims = np.empty(3, dtype=np.int64)
    width = cutoff.copy()
    if periodic:
        dims[0] = max(1, int(lam // cutoff[0]))
        width[0] = lam / dims[0]
        lo[0] = 0.0
    else:
        dims[0] = int((hi[0] - lo[0]) // cutoff[0]) + 1
    for a in (1, 2):
        dims[a] = int((hi[a] - lo[a]) // cutoff[a]) + 1
    cell = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        cell[i, 0] = min(max(int((q[i, 0] - lo[0]) // width[0]), 0), dims[0] - 1)
        for a in (1, 2):
            cell[i, a] = min(int((q[i, a] - lo[a]) // width[a]), dims[a] - 1)
    return cell, dims, width[0]


@njit(cache=True)
def _keys(cell, dims):  # pragma: no cover - numba
    """One int64 key per cell coordinate: (cx·ny + cy)·nz + cz."""
    out = np.empty(len(cell), dtype=np.int64)
    for i in range(len(cell)):
        out[i] = (cell[i, 0] * dims[1] + cell[i, 1]) * dims[2] + cell[i, 2]
    return out


@njit(cache=True)
def _slot(table_key, key):  # pragma: no cover - numba
    """The slot of ``key`` in the open-addressing table (its own, or the empty one it goes to)."""
    mask = uint64(len(table_key) - 1)
    h = (uint64(key) * uint64(11400714819323198485)) >> uint64(32)
    h &= mask
    while table_key[h] != -1 and table_key[h] != key:
        h = (h + uint64(1)) & mask
    return h


@njit(cache=True)
def _hash_cells(keys):  # pragma: no cover - numba
    """Atoms sorted by cell (counting sort): (order, start, table_key, table_cell).

    Cell c (numbered as first seen) holds order[start[c]:start[c + 1]]; the
    hash table maps a key to its cell (table_key −1: empty slot).
    """
    n = len(keys)
    size = 2
    while size < 2 * n:
        size *= 2
    table_key = np.full(size, -1, dtype=np.int64)
    table_cell = np.empty(size, dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    ncell = 0
    for i in range(n):
        h = _slot(table_key, keys[i])
        if table_key[h] == -1:
            table_key[h] = keys[i]
            table_cell[h] = ncell
            ncell += 1
        cell_of[i] = table_cell[h]
    start = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        start[cell_of[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    return order, start, table_key, table_cell


@njit(cache=True)
def _fold(P, cellx, lam, frame, order, start, periodic):  # pragma: no cover - numba
    """Blocks folded into one period: (q_t, fold_t, fold_b, box), atoms in slots t.

    Block b's atoms move together by fold_b periods, so that its mean lies in
    [0, λ) along cell[0]; q_t are their coordinates in ``frame`` (x along
    cell[0]), slot by slot (atom order[t] in slot t), and box[b] = (lo, hi)
    their bounding box.
    """
    n, nb = len(P), len(start) - 1
    q = np.empty_like(P)
    fold_t = np.zeros(n, dtype=np.int64)
    fold_b = np.zeros(nb, dtype=np.int64)
    box = np.empty((nb, 6))
    for b in range(nb):
        f = 0
        if periodic:
            s = 0.0
            for t in range(start[b], start[b + 1]):
                i = order[t]
                s += P[i, 0] * cellx[0] + P[i, 1] * cellx[1] + P[i, 2] * cellx[2]
            f = int(np.floor(s / ((start[b + 1] - start[b]) * lam * lam)))
        fold_b[b] = f
        box[b, :3], box[b, 3:] = np.inf, -np.inf
        for t in range(start[b], start[b + 1]):
            i = order[t]
            fold_t[t] = f
            for a in range(3):
                v = 0.0
                for c in range(3):
                    v += (P[i, c] - f * cellx[c]) * frame[c, a]
                q[t, a] = v
                box[b, a] = min(box[b, a], v)
                box[b, 3 + a] = max(box[b, 3 + a], v)
    return q, fold_t, fold_b, box


@njit(cache=True, inline="always")
def _gap(lo_a, hi_a, lo_b, hi_b):  # pragma: no cover - numba
    """The gap between intervals [lo_a, hi_a] and [lo_b, hi_b] (0 if they overlap)."""
    g = lo_b - hi_a
    h = lo_a - hi_b
    g = g if g > h else h
    return g if g > 0.0 else 0.0


@njit(cache=True, inline="always")
def _gap2(box, A, B, shift):  # pragma: no cover - numba
    """The squared distance between the boxes of blocks A and B (B moved by shift along x)."""
    gx = _gap(box[A, 0], box[A, 3], box[B, 0] + shift, box[B, 3] + shift)
    gy = _gap(box[A, 1], box[A, 4], box[B, 1], box[B, 4])
    gz = _gap(box[A, 2], box[A, 5], box[B, 2], box[B, 5])
    return gx * gx + gy * gy + gz * gz


@njit(cache=True)
def _box_rest_bound2(x0, x1, y0, y1, z0, z1, gxx, gxy, gyy, rest, B, mode, n,
                     L):  # pragma: no cover - numba
    """An upper bound on D² = Δ·ḡ·Δ from the material box [x0, x1]×[y0, y1]×[z0, z1], whose
    metric is bounded by (gxx, ``|gxy|``, gyy), to block B (at image n).

    A cylinder takes the least over the images −1, 0, 1 (the atoms' nearest
    material image is no farther than any one of them).
    """
    dy = max(abs(rest[B, 3] - y0), abs(rest[B, 2] - y1))
    dz = max(abs(rest[B, 5] - z0), abs(rest[B, 4] - z1))
    gxx, gxy, gyy = max(gxx, rest[B, 6]), max(gxy, rest[B, 7]), max(gyy, rest[B, 8])
    best = np.inf
    for m in range(-1, 2):
        if (mode == CLOSED) or m == 0:
            shift = (n if mode == CELL else m) * L
            dx = max(abs(rest[B, 1] + shift - x0), abs(rest[B, 0] + shift - x1))
            best = min(best, gxx * dx * dx + 2.0 * gxy * dx * dy + gyy * dy * dy + dz * dz)
    return best


@njit(cache=True)
def _rest_bound2(rest, A, B, mode, n, L):  # pragma: no cover - numba
    """:func:`_box_rest_bound2` over the atom pairs of blocks A and B (B at image n)."""
    return _box_rest_bound2(rest[A, 0], rest[A, 1], rest[A, 2], rest[A, 3], rest[A, 4],
                            rest[A, 5], rest[A, 6], rest[A, 7], rest[A, 8], rest, B, mode, n, L)


@njit(cache=True)
def _far(X, g, L, mode, i, j, n, m2):  # pragma: no cover - numba
    """Whether atoms i and j (image n of j; rows of X and g) are farther than √m2 apart at rest."""
    dx = X[j, 0] - X[i, 0]
    if mode == CELL:
        dx += n * L
    elif mode == CLOSED:
        dx -= L * np.round(dx / L)
    dy, dz = X[j, 1] - X[i, 1], X[j, 2] - X[i, 2]
    gxx = 0.5 * (g[i, 0] + g[j, 0])
    gxy = 0.5 * (g[i, 1] + g[j, 1])
    gyy = 0.5 * (g[i, 2] + g[j, 2])
    return gxx * dx * dx + 2.0 * gxy * dx * dy + gyy * dy * dy + dz * dz > m2


@njit(cache=True)
def _block_pairs(L, mode, cut2, m2, lam, box, rest, fold_b, cell, dims, reach, border, bstart,
                 table_key, table_cell):  # pragma: no cover - numba
    """The pairs of blocks (A, B, k: B at image k across the period) whose atoms may make far
    pairs within √cut2: rows of an (M, 3) array.

    Cell by cell of the block grid, its blocks against those of each
    neighbouring cell forward of it (offset after (0, 0, 0) in order, or the
    cell itself), so each pair of blocks is met once; kept if it passes
    :func:`_gap2` and :func:`_rest_bound2`.
    """
    periodic = mode == CELL
    reach = max(reach, 1) if periodic else 1  # x cells to look across: ⌈(cut + 2 h)/width⌉
    box_c, rest_c, fold_c = box[border], rest[border], fold_b[border]  # blocks in cell order
    out = np.empty((1024, 3), dtype=np.int64)
    m = 0
    for c in range(len(bstart) - 1):
        c0 = cell[border[bstart[c]]]
        for dx in range(0, reach + 1):
            cx, k = c0[0] + dx, 0
            if periodic:
                k = cx // dims[0]
                cx -= k * dims[0]
            elif cx >= dims[0]:
                continue
            for dy in range(-1 if dx > 0 else 0, 2):
                cy = c0[1] + dy
                if cy < 0 or cy >= dims[1]:
                    continue
                for dz in range(-1 if dx > 0 or dy > 0 else 0, 2):
                    cz = c0[2] + dz
                    if cz < 0 or cz >= dims[2]:
                        continue
                    same = dx == 0 and dy == 0 and dz == 0
                    h = _slot(table_key, (cx * dims[1] + cy) * dims[2] + cz)
                    if table_key[h] == -1:
                        continue
                    c2 = table_cell[h]
                    for ta in range(bstart[c], bstart[c + 1]):
                        for tb in range(ta if same else bstart[c2], bstart[c2 + 1]):
                            if _gap2(box_c, ta, tb, k * lam) >= cut2:
                                continue
                            if _rest_bound2(rest_c, ta, tb, mode, k + fold_c[ta] - fold_c[tb],
                                            L) <= m2:
                                continue
                            if m == len(out):
                                out = _grow(out)
                            out[m, 0], out[m, 1], out[m, 2] = border[ta], border[tb], k
                            m += 1
    return out[:m]


@njit(cache=True)
def _atom_pairs(blocks, q, shift_t, fold_t, fold_b, X, g, L, mode, cut2, m2, lam, order, start,
                box, rest):  # pragma: no cover - numba
    """The far pairs within √cut2 among the atoms of the block pairs (A, B, k) in ``blocks``:
    (i_p, j_p, n_p) (see :func:`far_pairs`).

    By slots (q, shift_t, fold_t, X, g are in slot order, contiguous per
    block). An atom of A farther than √cut2 from B's box, or nearer than √m2
    at rest to all of B (:func:`_atom_rest_bound2`), is passed over whole.
    Each pair is stored once, as (i, j, n) with j > i (or j = i and n > 0),
    turned round to (j, i, −n) if need be; a block against itself (A = B,
    k = 0) meets each pair both ways round and keeps that one.
    """
    out = np.empty((max(1024, 2 * len(blocks)), 3), dtype=np.int64)
    m = 0
    for r in range(len(blocks)):
        A, B, k = blocks[r, 0], blocks[r, 1], blocks[r, 2]
        shift = k * lam
        itself = A == B and k == 0
        for s in range(start[A], start[A + 1]):
            gx = _gap(q[s, 0], q[s, 0], box[B, 0] + shift, box[B, 3] + shift)
            gy = _gap(q[s, 1], q[s, 1], box[B, 1], box[B, 4])
            gz = _gap(q[s, 2], q[s, 2], box[B, 2], box[B, 5])
            if gx * gx + gy * gy + gz * gz >= cut2:
                continue
            if _atom_rest_bound2(X, g, s, rest, B, mode, k + fold_t[s] - fold_b[B], L) <= m2:
                continue
            i = order[s]
            for t in range(start[B], start[B + 1]):
                j = order[t]
                n = k + shift_t[s] - shift_t[t]
                flip = j < i or (j == i and n < 0)
                if (itself and flip) or (j == i and n == 0):
                    continue
                ux = q[t, 0] + shift - q[s, 0]
                uy, uz = q[t, 1] - q[s, 1], q[t, 2] - q[s, 2]
                if ux * ux + uy * uy + uz * uz >= cut2:
                    continue
                if not _far(X, g, L, mode, s, t, k + fold_t[s] - fold_t[t], m2):
                    continue
                if m == len(out):
                    out = _grow(out)
                if flip:
                    out[m, 0], out[m, 1], out[m, 2] = j, i, -n
                else:
                    out[m, 0], out[m, 1], out[m, 2] = i, j, n
                m += 1
    return out[:m, 0].copy(), out[:m, 1].copy(), out[:m, 2].copy()


@njit(cache=True)
def _atom_rest_bound2(X, g, i, rest, B, mode, n, L):  # pragma: no cover - numba
    """:func:`_box_rest_bound2` between the atom in row i of X, g and block B."""
    return _box_rest_bound2(X[i, 0], X[i, 0], X[i, 1], X[i, 1], X[i, 2], X[i, 2], g[i, 0],
                            abs(g[i, 1]), g[i, 2], rest, B, mode, n, L)


@njit(cache=True)
def _grow(a):  # pragma: no cover - numba
    """Twice the rows of a, a copied in."""
    out = np.empty((2 * len(a),) + a.shape[1:], dtype=a.dtype)
    out[:len(a)] = a
    return out
