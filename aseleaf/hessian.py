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

from .contact.term import _u
from .kernels.nearest_image import nearest_bond

__all__ = ["BondPattern", "BondHessian", "bond_hessian", "hessian", "hessian_with_cell",
           "frechet_hessian", "bond_pattern"]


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
        self.n_atoms, self.cell = n, bool(cell)
        self.bptr, self.bcol = _block_csr(m, np.concatenate(rows), np.concatenate(cols))
        self.slot_b4 = _slots(self.bptr, self.bcol, np.stack([i_b, j_b, i_b, j_b], axis=1),
                              np.stack([i_b, j_b, j_b, i_b], axis=1))
        # blocks (i, c) and (c, i) of each atom, and (c, c); empty without the cell
        atoms = np.arange(n) if cell else np.arange(0)
        self.slot_ic = _slots(self.bptr, self.bcol, atoms, np.full_like(atoms, n))
        self.slot_ci = _slots(self.bptr, self.bcol, np.full_like(atoms, n), atoms)
        self.slot_cc = int(_slots(self.bptr, self.bcol, np.array([n]), np.array([n]))[0]
                           ) if cell else -1
        self.indptr = np.empty(3 * m + 1, dtype=np.int64)
        self.indices = np.empty(9 * len(self.bcol), dtype=np.int32)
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
def _block_csr(m, rows, cols):  # pragma: no cover - numba
    """(bptr, bcol): the block CSR pattern of the pairs (rows, cols) in an m × m block
    matrix, duplicates merged and each row's columns sorted (a counting sort by row)."""
    start = np.zeros(m + 1, dtype=np.int64)
    for r in rows:
        start[r + 1] += 1
    for r in range(m):
        start[r + 1] += start[r]
    fill = start[:-1].copy()
    col = np.empty(len(rows), dtype=np.int64)
    for k in range(len(rows)):
        col[fill[rows[k]]] = cols[k]
        fill[rows[k]] += 1
    bptr = np.zeros(m + 1, dtype=np.int64)
    bcol = np.empty(len(rows), dtype=np.int64)
    q = 0
    for r in range(m):
        row = np.sort(col[start[r]:start[r + 1]])
        for k in range(len(row)):
            if k == 0 or row[k] != row[k - 1]:
                bcol[q] = row[k]
                q += 1
        bptr[r + 1] = q
    return bptr, bcol[:q].copy()


@njit(cache=True)
def _slots(bptr, bcol, rows, cols):  # pragma: no cover - numba
    """The block index of each (rows, cols) pair (same shape) in the pattern (bptr, bcol)."""
    flat_r, flat_c = rows.ravel(), cols.ravel()
    out = np.empty(len(flat_r), dtype=np.int64)
    for k in range(len(flat_r)):
        r, c = flat_r[k], flat_c[k]
        out[k] = -1
        for p in range(bptr[r], bptr[r + 1]):
            if bcol[p] == c:
                out[k] = p
                break
    return out.reshape(rows.shape)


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
def _bond_blocks(pos, cellx, i_b, j_b, rest2_b, coef, project, h_b6, n_b,
                 grad_c):  # pragma: no cover - numba
    """Each bond's block H_b (the 6 entries of :func:`_block`) into h_b6, its period shift
    n_b (u_b = x_j − x_i + n_b c, the nearest image along cellx, as the reference kernel)
    and grad_c += ∂E/∂c = Σ_b n_b ∂E/∂u_b, ∂E/∂u_b = coef·d_b u_b."""
    cc = cellx[0] * cellx[0] + cellx[1] * cellx[1] + cellx[2] * cellx[2]
    for b in range(len(i_b)):
        ux, uy, uz = nearest_bond(pos, cellx, 0.0, i_b[b], j_b[b], 0)  # x_j − x_i, then
        w = np.round((ux * cellx[0] + uy * cellx[1] + uz * cellx[2]) / cc) if cc > 0.0 else 0.0
        ux -= w * cellx[0]                                              # its nearest image
        uy -= w * cellx[1]
        uz -= w * cellx[2]
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        h = _block(coef, ux, uy, uz, d, project)
        for q in range(6):
            h_b6[b, q] = h[q]
        n_b[b] = -w
        g = coef * d * -w
        grad_c[0] += g * ux
        grad_c[1] += g * uy
        grad_c[2] += g * uz


@njit(cache=True)
def _scatter_blocks(i_b, j_b, h_b6, n_b, bptr, slot_b4, slot_ic, slot_ci, slot_cc,
                    data):  # pragma: no cover - numba
    """data += the bonds' blocks on the pattern: +H_b at (i, i) and (j, j), −H_b at (i, j)
    and (j, i); with the cell node (slot_cc ≥ 0) JᵀH_bJ for J = [−I, I, n_b I]."""
    n = len(bptr) - 2 if slot_cc >= 0 else len(bptr) - 1
    for b in range(len(i_b)):
        i, j = i_b[b], j_b[b]
        h = (h_b6[b, 0], h_b6[b, 1], h_b6[b, 2], h_b6[b, 3], h_b6[b, 4], h_b6[b, 5])
        _add_block(data, bptr, i, slot_b4[b, 0], 1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 1], 1.0, h)
        _add_block(data, bptr, i, slot_b4[b, 2], -1.0, h)
        _add_block(data, bptr, j, slot_b4[b, 3], -1.0, h)
        shift = n_b[b]
        if slot_cc >= 0 and shift != 0.0:
            _add_block(data, bptr, i, slot_ic[i], -shift, h)
            _add_block(data, bptr, n, slot_ci[i], -shift, h)
            _add_block(data, bptr, j, slot_ic[j], shift, h)
            _add_block(data, bptr, n, slot_ci[j], shift, h)
            _add_block(data, bptr, n, slot_cc, shift * shift, h)


@njit(cache=True)
def _bond_matvec(i_b, j_b, h_b6, v, out):  # pragma: no cover - numba
    """out = H v for the bond part (positions only): out_i −= H_b(v_j − v_i), out_j += it."""
    out[:] = 0.0
    for b in range(len(i_b)):
        i, j = i_b[b], j_b[b]
        dx, dy, dz = v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], v[j, 2] - v[i, 2]
        xx, yy, zz, yz, xz, xy = h_b6[b, 0], h_b6[b, 1], h_b6[b, 2], h_b6[b, 3], h_b6[b, 4], \
            h_b6[b, 5]
        tx = xx * dx + xy * dy + xz * dz
        ty = xy * dx + yy * dy + yz * dz
        tz = xz * dx + yz * dy + zz * dz
        out[i, 0] -= tx
        out[i, 1] -= ty
        out[i, 2] -= tz
        out[j, 0] += tx
        out[j, 1] += ty
        out[j, 2] += tz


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


class BondHessian:
    """The Hessian in the positions stored bond by bond: each bond's block H_b once.

    Assembling it costs 2.1–3.6 energy + forces calls on the Fig.
    `Membrane_setup` sheet (the CSR matrix on the :class:`BondPattern`: 18–19
    calls, most of it writing 51 MB), and ``h @ v`` runs over the bonds in
    0.4–0.7 of the time of the CSR product (measured by
    ``benchmarks/test_bench_newton.py assembly``). :meth:`tocsr` scatters it onto the
    pattern for a factorisation. The contact term's pairs, when on, are kept
    as a CSR matrix beside the bonds.
    """

    def __init__(self, i_b: np.ndarray, j_b: np.ndarray, h_b6: np.ndarray, n_b: np.ndarray,
                 contact: sp.csr_matrix | None, lattice):
        self.i_b, self.j_b, self.h_b6, self.n_b = i_b, j_b, h_b6, n_b
        self.contact, self.lattice = contact, lattice
        self.n_atoms = int(lattice.spec.layers * lattice.spec.ny * lattice.spec.nx)
        self.shape = (3 * self.n_atoms, 3 * self.n_atoms)
        self.dtype = np.dtype(np.float64)

    def __matmul__(self, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        if v.ndim == 2:
            return np.stack([self @ v[:, k] for k in range(v.shape[1])], axis=1)
        out = np.empty((self.n_atoms, 3))
        _bond_matvec(self.i_b, self.j_b, self.h_b6, np.ascontiguousarray(v).reshape(-1, 3),
                     out)
        out = out.ravel()
        return out if self.contact is None else out + self.contact @ v

    dot = matvec = __matmul__

    def tocsr(self, pattern: BondPattern | None = None, out: np.ndarray | None = None
              ) -> sp.csr_matrix:
        """The CSR matrix on ``pattern`` (default: the lattice's), written into ``out``
        (its data array) when given."""
        pattern = bond_pattern(self.lattice) if pattern is None else pattern
        if pattern.cell or pattern.n_atoms != self.n_atoms:
            raise ValueError(f"the pattern is for {pattern.n_atoms} atoms"
                             f"{' with the cell node' if pattern.cell else ''}, not "
                             f"{self.n_atoms} atoms without it")
        return _scatter(self, pattern, out, self.contact)


def bond_hessian(calc, atoms, project: bool = False, positions: np.ndarray | None = None,
                 out: BondHessian | None = None) -> BondHessian:
    """The :class:`BondHessian` of a :class:`~aseleaf.calculator.LeafCalculator` at ``atoms``
    (``positions`` (N, 3) replace the atoms' own); ``out`` lends its arrays."""
    pos = atoms.positions if positions is None else positions
    return _blocks(calc, pos, _cellx(atoms), project, cell=False, out=out)[0]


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
    return bond_hessian(calc, atoms, project, positions).tocsr(pattern, out)


def hessian_with_cell(calc, positions: np.ndarray, cellx: np.ndarray, project: bool = False,
                      pattern: BondPattern | None = None, out: np.ndarray | None = None
                      ) -> tuple[sp.csr_matrix, np.ndarray]:
    """(H, ∂E/∂c): the Hessian in the positions and the period vector c = cell[0] together,
    (3N + 3) × (3N + 3) with c last, and the energy's gradient in c."""
    blocks, contact, grad_c = _blocks(calc, positions, cellx, project, cell=True)
    pattern = bond_pattern(calc.lattice, cell=True) if pattern is None else pattern
    if not pattern.cell:
        raise ValueError("the pattern has no cell node")
    return _scatter(blocks, pattern, out, contact), grad_c


def _blocks(calc, positions, cellx, project: bool, cell: bool, out: BondHessian | None = None):
    """(BondHessian, contact CSR or None, ∂E/∂c): the bonds' blocks and the contact pairs',
    the latter (3N + 3)-square with the cell node when ``cell``."""
    lat = calc.lattice
    pos = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 3)
    cellx = np.ascontiguousarray(cellx, dtype=np.float64)
    K, a = calc.parameters["K"], calc.parameters["sheet"].get("a", 1.0)
    i_b, j_b, rest2_b = _bonds(calc)
    if out is None or out.lattice is not lat:
        h_b6, n_b = np.empty((len(i_b), 6)), np.empty(len(i_b))
    else:
        h_b6, n_b = out.h_b6, out.n_b
    grad_c = np.zeros(3)
    _bond_blocks(pos, cellx, i_b, j_b, rest2_b, 2.0 * K / a, bool(project), h_b6, n_b, grad_c)
    contact = None
    term = calc.contact_term
    if term is not None:
        i_p, j_p, n_p = term.pairs(pos, cellx)
        rc = term.params.radius
        rows, cols, vals = _contact_coo(pos, cellx, i_p, j_p, n_p, rc * rc, 4.0 * term.scale,
                                        bool(project), len(pos) if cell else -1, grad_c)
        if len(vals):
            m = 3 * (len(pos) + cell)
            contact = sp.csr_matrix((vals, (rows, cols)), shape=(m, m))
    return BondHessian(i_b, j_b, h_b6, n_b, None if cell else contact, lat), contact, grad_c


def _scatter(blocks: BondHessian, pattern: BondPattern, out, contact) -> sp.csr_matrix:
    data = pattern.empty() if out is None else out
    data[:] = 0.0
    _scatter_blocks(blocks.i_b, blocks.j_b, blocks.h_b6, blocks.n_b, pattern.bptr,
                    pattern.slot_b4, pattern.slot_ic, pattern.slot_ci, pattern.slot_cc, data)
    h = pattern.matrix(data)
    if contact is not None:
        h = h + contact
        h.sort_indices()
    return h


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
