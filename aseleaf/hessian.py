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

__all__ = ["BondPattern", "hessian", "hessian_with_cell", "frechet_hessian", "bond_pattern"]


class BondPattern:
    """The sparsity pattern of the bond Hessian of one sheet and each bond's place in it.

    ``indptr``/``indices`` are the scalar CSR pattern (3N × 3N, sorted
    columns); block p of block row I (the p-th of its m_I blocks, columns
    sorted) holds entry (3I + α, 3J + β) at data index
    9·bptr[I] + 3α·m_I + 3(p − bptr[I]) + β. ``slot_b4`` holds, per bond,
    the block indices of (i, i), (j, j), (i, j), (j, i).
    """

    def __init__(self, n_atoms: int, i_b: np.ndarray, j_b: np.ndarray, cell: bool = False):
        n = int(n_atoms)
        m = n + 1 if cell else n  # with the cell vector c = cell[0] as a node after the atoms
        i_b = np.asarray(i_b, dtype=np.int64)
        j_b = np.asarray(j_b, dtype=np.int64)
        rows, cols = [np.arange(m), i_b, j_b], [np.arange(m), j_b, i_b]
        if cell:  # every atom's bonds may cross the period (nearest image): a full row
            rows += [np.arange(n), np.full(n, n)]
            cols += [np.full(n, n), np.arange(n)]
        key = np.unique(np.concatenate(rows) * m + np.concatenate(cols))
        brow, bcol = key // m, key % m
        self.n_atoms, self.cell = n, bool(cell)
        self.bptr = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(np.bincount(brow, minlength=m), out=self.bptr[1:])
        self.bcol = bcol.astype(np.int64)
        self.slot_b4 = np.stack([np.searchsorted(key, i_b * m + i_b),
                                 np.searchsorted(key, j_b * m + j_b),
                                 np.searchsorted(key, i_b * m + j_b),
                                 np.searchsorted(key, j_b * m + i_b)], axis=1).astype(np.int64)
        # blocks (i, c) and (c, i) of each atom, and (c, c); empty without the cell
        atoms = np.arange(n) if cell else np.arange(0)
        self.slot_ic = np.searchsorted(key, atoms * m + n).astype(np.int64)
        self.slot_ci = np.searchsorted(key, n * m + atoms).astype(np.int64)
        self.slot_cc = int(np.searchsorted(key, n * m + n)) if cell else -1
        self.indptr = np.empty(3 * m + 1, dtype=np.int64)
        self.indices = np.empty(9 * len(key), dtype=np.int32)
        _scalar_pattern(self.bptr, self.bcol, self.indptr, self.indices)

    @property
    def nnz(self) -> int:
        return len(self.indices)

    def empty(self) -> np.ndarray:
        return np.zeros(self.nnz)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The CSR matrix on this pattern with ``data`` (not copied)."""
        n = 3 * (self.n_atoms + self.cell)
        m = sp.csr_matrix((data, self.indices, self.indptr), shape=(n, n))
        m.has_sorted_indices = True
        return m


def bond_pattern(lattice, cell: bool = False) -> BondPattern:
    """The :class:`BondPattern` of a :class:`~aseleaf.lattice.Lattice`'s bonds (and of the
    cell vector c = cell[0] as one more node, with ``cell``)."""
    s = lattice.spec
    return BondPattern(s.layers * s.ny * s.nx, lattice.i_b, lattice.j_b, cell=cell)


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
def _assemble_bonds(pos, cellx, i_b, j_b, rest2_b, coef, project, bptr, slot_b4,
                    slot_ic, slot_ci, slot_cc, data, grad_c):  # pragma: no cover - numba
    """data += Σ_b the blocks of H_b (nearest image along cellx, as the reference kernel).

    With the cell node (slot_cc ≥ 0), u_b = x_j − x_i + n c (n the shift after the
    nearest image) also depends on c: J = [−I, I, nI] and the blocks are JᵀH_bJ;
    and grad_c += ∂E/∂c = Σ_b n ∂E/∂u_b, ∂E/∂u_b = coef·d_b u_b.
    """
    cc = cellx[0] * cellx[0] + cellx[1] * cellx[1] + cellx[2] * cellx[2]
    n = len(pos)
    for b in range(len(i_b)):
        i, j = i_b[b], j_b[b]
        ux, uy, uz = nearest_bond(pos, cellx, 0.0, i, j, 0)  # x_j − x_i, then its image:
        w = np.round((ux * cellx[0] + uy * cellx[1] + uz * cellx[2]) / cc) if cc > 0.0 else 0.0
        ux -= w * cellx[0]
        uy -= w * cellx[1]
        uz -= w * cellx[2]
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        h = _block(coef, ux, uy, uz, d, project)
        _add_block(data, bptr, i, slot_b4[b, 0], 1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 1], 1.0, h)
        _add_block(data, bptr, i, slot_b4[b, 2], -1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 3], -1.0, h)
        shift = -w
        if slot_cc >= 0 and shift != 0.0:
            _add_block(data, bptr, i, slot_ic[i], -shift, h)
            _add_block(data, bptr, n, slot_ci[i], -shift, h)
            _add_block(data, bptr, j, slot_ic[j], shift, h)
            _add_block(data, bptr, n, slot_ci[j], shift, h)
            _add_block(data, bptr, n, slot_cc, shift * shift, h)
            g = coef * d * shift
            grad_c[0] += g * ux
            grad_c[1] += g * uy
            grad_c[2] += g * uz


@njit(cache=True)
def _contact_coo(pos, cellx, i_p, j_p, n_p, rc2, coef, project, cell_node,
                 grad_c):  # pragma: no cover - numba
    """COO triplets (row, col, value) of the active contact pairs' blocks (|u| < r_c).

    With a cell node (``cell_node`` ≥ 0) a pair across the period (n ≠ 0) adds
    JᵀH J for J = [−I, I, nI] as the bonds do, and n ∂E/∂u to grad_c.
    """
    m = 0
    for p in range(len(i_p)):
        ux, uy, uz = _u(pos, cellx, i_p[p], j_p[p], n_p[p])
        m += ux * ux + uy * uy + uz * uz < rc2
    rows = np.empty(81 * m, dtype=np.int64)
    cols = np.empty(81 * m, dtype=np.int64)
    vals = np.empty(81 * m)
    q = 0
    for p in range(len(i_p)):
        i, j, s = i_p[p], j_p[p], n_p[p]
        ux, uy, uz = _u(pos, cellx, i, j, s)
        d = ux * ux + uy * uy + uz * uz - rc2
        if d >= 0.0:
            continue
        xx, yy, zz, yz, xz, xy = _block(coef, ux, uy, uz, d, project)
        blk = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        parts = [(i, i, 1.0), (j, j, 1.0), (i, j, -1.0), (j, i, -1.0)]
        if cell_node >= 0 and s != 0:
            c = cell_node
            parts += [(i, c, -s), (c, i, -s), (j, c, 1.0 * s), (c, j, 1.0 * s), (c, c, s * s)]
            g = coef * d * s
            grad_c[0] += g * ux
            grad_c[1] += g * uy
            grad_c[2] += g * uz
        for (r0, c0, sign) in parts:
            for a in range(3):
                for b in range(3):
                    rows[q] = 3 * r0 + a
                    cols[q] = 3 * c0 + b
                    vals[q] = sign * blk[a][b]
                    q += 1
    return rows[:q], cols[:q], vals[:q]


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
    pos = atoms.positions if positions is None else positions
    return _assemble(calc, pos, _cellx(atoms), project, pattern, out, cell=False)[0]


def hessian_with_cell(calc, positions: np.ndarray, cellx: np.ndarray, project: bool = False,
                      pattern: BondPattern | None = None, out: np.ndarray | None = None
                      ) -> tuple[sp.csr_matrix, np.ndarray]:
    """(H, ∂E/∂c): the Hessian in the positions and the period vector c = cell[0] together,
    (3N + 3) × (3N + 3) with c last, and the energy's gradient in c."""
    return _assemble(calc, positions, cellx, project, pattern, out, cell=True)


def _assemble(calc, positions, cellx, project, pattern, out, cell: bool):
    lat = calc.lattice
    pattern = pattern if pattern is not None else bond_pattern(lat, cell=cell)
    if pattern.cell != cell:
        raise ValueError(f"the pattern {'has' if pattern.cell else 'has no'} cell node")
    data = pattern.empty() if out is None else out
    data[:] = 0.0
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 3)
    cellx = np.ascontiguousarray(cellx, dtype=np.float64)
    K, a = calc.parameters["K"], calc.parameters["sheet"].get("a", 1.0)
    grad_c = np.zeros(3)
    _assemble_bonds(pos, cellx, *_bonds(calc), 2.0 * K / a, bool(project), pattern.bptr,
                    pattern.slot_b4, pattern.slot_ic, pattern.slot_ci, pattern.slot_cc, data,
                    grad_c)
    h = pattern.matrix(data)
    term = calc.contact_term
    if term is not None:
        i_p, j_p, n_p = term.pairs(pos, cellx)
        rc = term.params.radius
        rows, cols, vals = _contact_coo(pos, cellx, i_p, j_p, n_p, rc * rc, 4.0 * term.scale,
                                        bool(project), len(pos) if cell else -1, grad_c)
        if len(vals):
            h = h + sp.csr_matrix((vals, (rows, cols)), shape=h.shape)
            h.sort_indices()
    return h, grad_c


def frechet_period_only(filt) -> bool:
    """Whether ``filt`` is a FrechetCellFilter that frees the period alone (mask xx), its
    original cell diagonal: the case :func:`frechet_hessian` covers."""
    from ase.filters import FrechetCellFilter

    if not isinstance(filt, FrechetCellFilter):
        return False
    util = filt._utility
    mask = np.asarray(util.mask3x3, dtype=float)
    orig = np.asarray(filt.orig_cell, dtype=float)
    xx_only = np.zeros((3, 3))
    xx_only[0, 0] = 1.0
    return (np.array_equal(mask, xx_only) and not util.hydrostatic_strain
            and float(filt.cell_factor) == float(len(filt.atoms))  # as ASE's get_positions
            and not util.constant_volume and util.scalar_pressure == 0.0
            and np.count_nonzero(orig - np.diag(np.diag(orig))) == 0)


def frechet_hessian(filt, gradient: np.ndarray, x: np.ndarray | None = None,
                    project: bool = False, pattern: BondPattern | None = None,
                    out: np.ndarray | None = None) -> sp.csr_matrix:
    """The Hessian in the 3N + 9 coordinates of ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0,
    0, 0])`` (:func:`frechet_period_only`): the positions p in the original cell and
    U = f·log(N F), F = diag(e^u, 1, 1), u = U_xx/f − log N, f = ``exp_cell_factor``,
    N the ``cell_factor`` (ASE's default and what its get_positions assumes: len(atoms)).

    The atoms are at r = F p and the period at c = e^u c₀, so with D = ∂r/∂p and
    t = ∂(r, c)/∂u = (r_x x̂ per atom, c), the chain rule on
    :func:`hessian_with_cell`'s H and its gradients (g_r, g_c) gives
    H_pp = D H_rr D, H_pu = D (Ht)_r + e^u g_r,x and H_uu = tᵀHt + Σ r_x g_r,x + c·g_c,
    then divided by f (once or twice) for U_xx. The eight masked cell coordinates,
    whose forces are zero, get the unit diagonal. ``gradient`` is the filter's
    (−``filt.get_forces()``, flat) at ``x`` (default: its positions).
    """
    atoms, n = filt.atoms, len(filt.atoms)
    x = filt.get_positions().ravel() if x is None else np.asarray(x).ravel()
    f = float(filt.exp_cell_factor)
    u = x[3 * n] / f - np.log(float(filt.cell_factor))  # ASE stores f·log(cell_factor·F)
    e = float(np.exp(u))
    r = x[:3 * n].reshape(n, 3).copy()
    r[:, 0] *= e
    cellx = np.asarray(filt.orig_cell, dtype=float)[0] * e
    h, g_c = hessian_with_cell(atoms.calc, r, cellx, project=project, pattern=pattern, out=out)
    g_r = np.asarray(gradient, dtype=float)[:3 * n].copy()
    g_r[0::3] /= e                                   # g_p = D g_r
    d = np.ones(3 * n)
    d[0::3] = e
    t = np.zeros(3 * n + 3)
    t[0:3 * n:3] = r[:, 0]
    t[3 * n:] = cellx
    ht = h @ t
    h_rr = h[:3 * n, :3 * n]
    dm = sp.diags(d)
    h_pp = dm @ h_rr @ dm
    h_pu = d * ht[:3 * n]
    h_pu[0::3] += e * g_r[0::3]
    h_uu = float(t @ ht + r[:, 0] @ g_r[0::3] + cellx @ g_c)
    col = sp.csr_matrix(h_pu[:, None] / f)
    corner = sp.csr_matrix(np.array([[h_uu / f**2]]))
    out_m = sp.bmat([[h_pp, col, None], [col.T, corner, None], [None, None, sp.identity(8)]],
                    format="csr")
    out_m.sort_indices()
    return out_m


def _bonds(calc) -> tuple[np.ndarray, ...]:
    """(i_b, j_b, rest2_b) of the calculator's lattice, kept on the calculator (the shift of
    each bond is taken from the positions, as the nearest image, at every assembly)."""
    key = "_hessian_bonds"
    cached = calc.__dict__.get(key)
    if cached is None or cached[0] is not calc.lattice:
        lat = calc.lattice
        cached = (lat, lat.i_b, lat.j_b, lat.rest2_b)
        calc.__dict__[key] = cached
    return cached[1:]
