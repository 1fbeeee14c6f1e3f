"""The exact Hessian of Eq. `energy2` (and of the contact term) as a sparse matrix.

Per bond b = (i, j), u_b = x_j + n_b c − x_i and d_b = |u_b|² − r_b², the
energy 𝒦/(2a) d_b² has gradient (2𝒦/a) d_b u_b in u_b and the 3×3 block

    H_b = (2𝒦/a) [d_b I + 2 u_b u_bᵀ],

with eigenvalues (2𝒦/a)(3|u_b|² − r_b²) along u_b and (2𝒦/a)(|u_b|² − r_b²)
across it. It enters the Hessian in the positions as +H_b at (i, i) and
(j, j) and −H_b at (i, j) and (j, i). A contact pair of
:mod:`aseleaf.contact` adds the same block with 𝒦/(2a) replaced by the
term's scale, while it is closer than r_c.

``project=True`` clamps each block's negative eigenvalues at 0 (the
per-element projection of projected Newton): the sum is then positive
semi-definite, zero only on rigid motions and floppy modes.

The block pattern of the bonds is fixed by the lattice, so it is built once
per sheet (:class:`BondPattern`) together with, for every bond, where its
four blocks sit in the data array; an assembly is then one compiled pass
over the bonds that writes the data in place: O(N), no Python per bond.
The matrix is CSR with sorted columns, symmetric, in units of 𝒦/a (𝒦a³ per
a²).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit

from ._kernels import nearest_bond
from .contact import _u

__all__ = ["BondPattern", "hessian", "bond_pattern"]


class BondPattern:
    """The sparsity pattern of the bond Hessian of one sheet and each bond's place in it.

    ``indptr``/``indices`` are the scalar CSR pattern (3N × 3N, sorted
    columns); block p of block row I (the p-th of its m_I blocks, columns
    sorted) holds entry (3I + α, 3J + β) at data index
    9·bptr[I] + 3α·m_I + 3(p − bptr[I]) + β. ``slot_b4`` holds, per bond,
    the block indices of (i, i), (j, j), (i, j), (j, i).
    """

    def __init__(self, n_atoms: int, i_b: np.ndarray, j_b: np.ndarray):
        n = int(n_atoms)
        i_b = np.asarray(i_b, dtype=np.int64)
        j_b = np.asarray(j_b, dtype=np.int64)
        rows = np.concatenate([np.arange(n), i_b, j_b])
        cols = np.concatenate([np.arange(n), j_b, i_b])
        key = np.unique(rows * n + cols)
        brow, bcol = key // n, key % n
        self.n_atoms = n
        self.bptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(brow, minlength=n), out=self.bptr[1:])
        self.bcol = bcol.astype(np.int64)
        self.slot_b4 = np.stack([np.searchsorted(key, i_b * n + i_b),
                                 np.searchsorted(key, j_b * n + j_b),
                                 np.searchsorted(key, i_b * n + j_b),
                                 np.searchsorted(key, j_b * n + i_b)], axis=1).astype(np.int64)
        self.diag_i = np.searchsorted(key, np.arange(n) * (n + 1)).astype(np.int64)
        self.indptr = np.empty(3 * n + 1, dtype=np.int64)
        self.indices = np.empty(9 * len(key), dtype=np.int32)
        _scalar_pattern(self.bptr, self.bcol, self.indptr, self.indices)
        self.row_b = brow  # block row of each block (for offsets)

    @property
    def nnz(self) -> int:
        return len(self.indices)

    def empty(self) -> np.ndarray:
        return np.zeros(self.nnz)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix on this pattern with ``data`` (not copied)."""
        n = 3 * self.n_atoms
        m = sp.csr_matrix((data, self.indices, self.indptr), shape=(n, n))
        m.has_sorted_indices = True
        return m


def bond_pattern(lattice) -> BondPattern:
    """The :class:`BondPattern` of a :class:`~aseleaf.lattice.Lattice`'s bonds."""
    s = lattice.spec
    return BondPattern(s.layers * s.ny * s.nx, lattice.i_b, lattice.j_b)


@njit(cache=True)
def _scalar_pattern(bptr, bcol, indptr, indices):  # pragma: no cover - numba
    """The scalar CSR pattern of a block CSR pattern with 3×3 blocks (see BondPattern)."""
    n = len(bptr) - 1
    for i in range(n):
        b0, m = bptr[i], bptr[i + 1] - bptr[i]
        for a in range(3):
            start = 9 * b0 + 3 * a * m
            indptr[3 * i + a] = start
            for p in range(m):
                c = bcol[b0 + p]
                for b in range(3):
                    indices[start + 3 * p + b] = 3 * c + b
    indptr[3 * n] = 9 * bptr[n]


@njit(cache=True, inline="always")
def _block(coef, ux, uy, uz, d, project):  # pragma: no cover - numba
    """The 6 entries (xx, yy, zz, yz, xz, xy) of coef·[d I + 2uuᵀ], clamped if project."""
    if project:
        uu = ux * ux + uy * uy + uz * uz
        along = max(d + 2.0 * uu, 0.0)  # eigenvalue along u (÷coef)
        across = max(d, 0.0)            # the two across it
        w = (along - across) / uu if uu > 0.0 else 0.0  # across·I + (along − across) ûûᵀ
        return (coef * (across + w * ux * ux), coef * (across + w * uy * uy),
                coef * (across + w * uz * uz), coef * w * uy * uz, coef * w * ux * uz,
                coef * w * ux * uy)
    return (coef * (d + 2.0 * ux * ux), coef * (d + 2.0 * uy * uy), coef * (d + 2.0 * uz * uz),
            coef * 2.0 * uy * uz, coef * 2.0 * ux * uz, coef * 2.0 * ux * uy)


@njit(cache=True, inline="always")
def _add_block(data, bptr, row, slot, sign, h):  # pragma: no cover - numba
    """data of block ``slot`` (in block row ``row``) += sign·h (h the 6 symmetric entries)."""
    m = bptr[row + 1] - bptr[row]
    base = 9 * bptr[row] + 3 * (slot - bptr[row])
    xx, yy, zz, yz, xz, xy = h
    data[base] += sign * xx
    data[base + 1] += sign * xy
    data[base + 2] += sign * xz
    base += 3 * m
    data[base] += sign * xy
    data[base + 1] += sign * yy
    data[base + 2] += sign * yz
    base += 3 * m
    data[base] += sign * xz
    data[base + 1] += sign * yz
    data[base + 2] += sign * zz


@njit(cache=True)
def _assemble_bonds(pos, cellx, i_b, j_b, shift_b, rest2_b, coef, project, bptr, slot_b4,
                    data):  # pragma: no cover - numba
    """data += Σ_b the blocks of H_b (nearest image along cellx, as the reference kernel)."""
    cc = cellx[0] * cellx[0] + cellx[1] * cellx[1] + cellx[2] * cellx[2]
    for b in range(len(i_b)):
        i, j = i_b[b], j_b[b]
        ux, uy, uz = nearest_bond(pos, cellx, cc, i, j, shift_b[b])
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        h = _block(coef, ux, uy, uz, d, project)
        _add_block(data, bptr, i, slot_b4[b, 0], 1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 1], 1.0, h)
        _add_block(data, bptr, i, slot_b4[b, 2], -1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 3], -1.0, h)


@njit(cache=True)
def _contact_coo(pos, cellx, i_p, j_p, n_p, rc2, coef, project):  # pragma: no cover - numba
    """COO triplets (row, col, value) of the active contact pairs' blocks (|u| < r_c)."""
    m = 0
    for p in range(len(i_p)):
        ux, uy, uz = _u(pos, cellx, i_p[p], j_p[p], n_p[p])
        m += ux * ux + uy * uy + uz * uz < rc2
    rows = np.empty(36 * m, dtype=np.int64)
    cols = np.empty(36 * m, dtype=np.int64)
    vals = np.empty(36 * m)
    q = 0
    for p in range(len(i_p)):
        i, j = i_p[p], j_p[p]
        ux, uy, uz = _u(pos, cellx, i, j, n_p[p])
        d = ux * ux + uy * uy + uz * uz - rc2
        if d >= 0.0:
            continue
        xx, yy, zz, yz, xz, xy = _block(coef, ux, uy, uz, d, project)
        blk = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        for (r0, c0, sign) in ((i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)):
            for a in range(3):
                for b in range(3):
                    rows[q] = 3 * r0 + a
                    cols[q] = 3 * c0 + b
                    vals[q] = sign * blk[a][b]
                    q += 1
    return rows, cols, vals


def _cellx(atoms) -> np.ndarray:
    return (np.array(atoms.cell[0], dtype=np.float64) if atoms.pbc[0] else np.zeros(3))


def hessian(calc, atoms, project: bool = False, pattern: BondPattern | None = None,
            out: np.ndarray | None = None, positions: np.ndarray | None = None
            ) -> sp.csr_matrix:
    """∂²E/∂x∂x of a :class:`~aseleaf.calculator.LeafCalculator` at ``atoms`` (3N × 3N CSR).

    Eq. `energy2`'s blocks, plus the contact term's when the calculator has
    one (its pairs as the calculator's Verlet list has them now); clamped
    block by block when ``project``. ``pattern`` (the sheet's
    :class:`BondPattern`) and ``out`` (its data array, overwritten) let a
    caller reuse both between calls; ``positions`` (N, 3) replaces the
    atoms' own.
    """
    lat = calc.lattice
    pattern = pattern if pattern is not None else bond_pattern(lat)
    data = pattern.empty() if out is None else out
    data[:] = 0.0
    pos = np.ascontiguousarray(atoms.positions if positions is None else positions,
                               dtype=np.float64).reshape(-1, 3)
    cellx = _cellx(atoms)
    K, a = calc.parameters["K"], calc.parameters["sheet"].get("a", 1.0)
    b = _bonds(calc)
    _assemble_bonds(pos, cellx, *b, 2.0 * K / a, bool(project), pattern.bptr, pattern.slot_b4,
                    data)
    h = pattern.matrix(data)
    term = calc.contact_term
    if term is not None:
        i_p, j_p, n_p = term.pairs(pos, cellx)
        rc = term.params.radius
        rows, cols, vals = _contact_coo(pos, cellx, i_p, j_p, n_p, rc * rc, 4.0 * term.scale,
                                        bool(project))
        if len(vals):
            h = h + sp.csr_matrix((vals, (rows, cols)), shape=h.shape)
            h.sort_indices()
    return h


def _bonds(calc) -> tuple[np.ndarray, ...]:
    """(i_b, j_b, shift_b, rest2_b) of the calculator's lattice, kept on the calculator."""
    key = "_hessian_bonds"
    cached = calc.__dict__.get(key)
    if cached is None or cached[0] is not calc.lattice:
        lat = calc.lattice
        cached = (lat, lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b)
        calc.__dict__[key] = cached
    return cached[1:]
