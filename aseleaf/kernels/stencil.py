"""The stencil: Eq. `energy2`'s forces in one fused pass over the rows of the grid.

:func:`stencil_rows` is the fast kernel (:func:`stencil_parallel` runs it on
blocks of rows, one per thread). Rows are copied in turn into a rolling
buffer of three rows (x, y, z apart, with ghost columns that hold the
periodic images x_{nx−1} − c and x_0 + c), and each atom sums its own force
from all its bonds (each bond is evaluated from both ends; the writes are
each atom's own, so there is no scatter and no race). Neighbours are the
offsets of :mod:`aseleaf.kernels.grid`; free ends (columns 0 and nx − 1) go
by :func:`aseleaf.kernels.nearest_image.atom_sums`.

It takes no nearest image: it reports the largest ``|u_b|²``, and when that
reaches λ²/4 (λ = ``|cell[0]|``) the caller (:class:`aseleaf.LeafCalculator`)
unwraps (:func:`aseleaf.kernels.grid.unwrap`) and, failing that, uses
:func:`aseleaf.kernels.nearest_image.generic`, which takes the nearest image
of every bond. :func:`virial` gives Σ_b g_b ⊗ u_b from the stencil's forces.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, prange, types, uint64
from numba.extending import intrinsic

from .grid import forward, neighbour, rest_index
from .nearest_image import atom_sums

__all__ = ["stencil_rows", "stencil_parallel", "virial", "FASTMATH"]

#: floating-point freedoms for the sums: reassociation (vectorised reductions) and FMA
FASTMATH = {"reassoc", "contract", "nsz", "arcp"}


@intrinsic
def _bits(typingctx, x):  # pragma: no cover - numba typing
    """The IEEE bits of a float64 as an int64: ordered as the float for x ≥ 0.

    LLVM vectorises an integer max reduction but not a floating-point one, so
    the stretch ``max |u|²/r²`` is taken over these bits.
    """
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _float(typingctx, b):  # pragma: no cover - numba typing
    """The inverse of :func:`_bits`."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _by_row(S, bx, by, bz, m, xn, yn, zn, r2, inv):  # pragma: no cover - numba
    """One bond end, rest length of the row: (S + (d u, d²), ``|u|²``, ``|u|²/r²``).

    S = (Σ d u, Σ d²).
    """
    ux = bx[m] - xn
    uy = by[m] - yn
    uz = bz[m] - zn
    uu = ux * ux + uy * uy + uz * uz
    d = uu - r2
    return (S[0] + d * ux, S[1] + d * uy, S[2] + d * uz, S[3] + d * d), uu, uu * inv


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _by_bond(S, bx, by, bz, m, xn, yn, zn, rest, q):  # pragma: no cover - numba
    """One bond end, rest length rest[q] (0 for no bond, where also u = 0)."""
    ux = bx[m] - xn
    uy = by[m] - yn
    uz = bz[m] - zn
    uu = ux * ux + uy * uy + uz * uz
    r2 = rest[q]
    d = uu - r2
    return (S[0] + d * ux, S[1] + d * uy, S[2] + d * uz, S[3] + d * d), uu, uu / (r2 + 1e-300)


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _mx(a, b):  # pragma: no cover - numba
    return a if a > b else b  # one vmaxpd (x86 max has exactly this meaning)


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _max9(a0, a1, a2, a3, a4, a5, a6, a7, a8):  # pragma: no cover - numba
    """The bits of the largest of nine values ≥ 0, as a tree (short dependency chains)."""
    return _bits(_mx(_mx(_mx(a0, a1), _mx(a2, a3)), _mx(_mx(a4, a5), _mx(_mx(a6, a7), a8))))


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _keep_max(m, b):  # pragma: no cover - numba
    """The running max over bits: an integer select, which LLVM vectorises (not max())."""
    return b if b > m else m


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _cols9_row(b, own, ST, RS, IR, F, scale, c0, c1):  # pragma: no cover - numba
    """Columns c0…c1−1 of one row, 9 neighbours, rest lengths of the row.

    Atom c of the row is at b[:, own + c], its neighbour t at b[:, ST[t] + c]
    (b: the rolling buffer, x, y, z apart); its force, ×scale, goes to
    F[3c…3c+2] (F: the row's forces, flat: one store stream keeps LLVM's alias
    checks few enough for it to vectorise the loop). Rest lengths RS[t], 1/r²
    IR[t]. Returns (``max |u|²/r²``, ``max |u|²``, Σ d²).
    """
    bx, by, bz = b[0], b[1], b[2]
    o = uint64(own)
    s0, s1, s2, s3, s4, s5, s6, s7, s8 = (uint64(ST[0]), uint64(ST[1]), uint64(ST[2]),
                                          uint64(ST[3]), uint64(ST[4]), uint64(ST[5]),
                                          uint64(ST[6]), uint64(ST[7]), uint64(ST[8]))
    R0, R1, R2, R3, R4, R5, R6, R7, R8 = RS
    I0, I1, I2, I3, I4, I5, I6, I7, I8 = IR
    smax, umax, e = 0, 0, 0.0
    for c in range(uint64(c0), uint64(c1)):
        xn, yn, zn = bx[o + c], by[o + c], bz[o + c]
        S = (0.0, 0.0, 0.0, 0.0)
        S, u0, t0 = _by_row(S, bx, by, bz, s0 + c, xn, yn, zn, R0, I0)
        S, u1, t1 = _by_row(S, bx, by, bz, s1 + c, xn, yn, zn, R1, I1)
        S, u2, t2 = _by_row(S, bx, by, bz, s2 + c, xn, yn, zn, R2, I2)
        S, u3, t3 = _by_row(S, bx, by, bz, s3 + c, xn, yn, zn, R3, I3)
        S, u4, t4 = _by_row(S, bx, by, bz, s4 + c, xn, yn, zn, R4, I4)
        S, u5, t5 = _by_row(S, bx, by, bz, s5 + c, xn, yn, zn, R5, I5)
        S, u6, t6 = _by_row(S, bx, by, bz, s6 + c, xn, yn, zn, R6, I6)
        S, u7, t7 = _by_row(S, bx, by, bz, s7 + c, xn, yn, zn, R7, I7)
        S, u8, t8 = _by_row(S, bx, by, bz, s8 + c, xn, yn, zn, R8, I8)
        k = uint64(3) * c
        F[k] = scale * S[0]
        F[k + uint64(1)] = scale * S[1]
        F[k + uint64(2)] = scale * S[2]
        e += S[3]
        umax = _keep_max(umax, _max9(u0, u1, u2, u3, u4, u5, u6, u7, u8))
        smax = _keep_max(smax, _max9(t0, t1, t2, t3, t4, t5, t6, t7, t8))
    return _float(smax), _float(umax), e


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _cols9_bond(b, own, ST, rest, RQ, F, scale, c0, c1):  # pragma: no cover - numba
    """:func:`_cols9_row` with a rest length per bond: rest[RQ[t] + c]."""
    bx, by, bz = b[0], b[1], b[2]
    o = uint64(own)
    s0, s1, s2, s3, s4, s5, s6, s7, s8 = (uint64(ST[0]), uint64(ST[1]), uint64(ST[2]),
                                          uint64(ST[3]), uint64(ST[4]), uint64(ST[5]),
                                          uint64(ST[6]), uint64(ST[7]), uint64(ST[8]))
    q0, q1, q2, q3, q4, q5, q6, q7, q8 = (uint64(RQ[0]), uint64(RQ[1]), uint64(RQ[2]),
                                          uint64(RQ[3]), uint64(RQ[4]), uint64(RQ[5]),
                                          uint64(RQ[6]), uint64(RQ[7]), uint64(RQ[8]))
    smax, umax, e = 0, 0, 0.0
    for c in range(uint64(c0), uint64(c1)):
        xn, yn, zn = bx[o + c], by[o + c], bz[o + c]
        S = (0.0, 0.0, 0.0, 0.0)
        S, u0, t0 = _by_bond(S, bx, by, bz, s0 + c, xn, yn, zn, rest, q0 + c)
        S, u1, t1 = _by_bond(S, bx, by, bz, s1 + c, xn, yn, zn, rest, q1 + c)
        S, u2, t2 = _by_bond(S, bx, by, bz, s2 + c, xn, yn, zn, rest, q2 + c)
        S, u3, t3 = _by_bond(S, bx, by, bz, s3 + c, xn, yn, zn, rest, q3 + c)
        S, u4, t4 = _by_bond(S, bx, by, bz, s4 + c, xn, yn, zn, rest, q4 + c)
        S, u5, t5 = _by_bond(S, bx, by, bz, s5 + c, xn, yn, zn, rest, q5 + c)
        S, u6, t6 = _by_bond(S, bx, by, bz, s6 + c, xn, yn, zn, rest, q6 + c)
        S, u7, t7 = _by_bond(S, bx, by, bz, s7 + c, xn, yn, zn, rest, q7 + c)
        S, u8, t8 = _by_bond(S, bx, by, bz, s8 + c, xn, yn, zn, rest, q8 + c)
        k = uint64(3) * c
        F[k] = scale * S[0]
        F[k + uint64(1)] = scale * S[1]
        F[k + uint64(2)] = scale * S[2]
        e += S[3]
        umax = _keep_max(umax, _max9(u0, u1, u2, u3, u4, u5, u6, u7, u8))
        smax = _keep_max(smax, _max9(t0, t1, t2, t3, t4, t5, t6, t7, t8))
    return _float(smax), _float(umax), e


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _cols3_row(b, own, ST, RS, IR, F, scale, c0, c1):  # pragma: no cover - numba
    """Three more neighbours (a middle layer's layer below), added to F."""
    bx, by, bz = b[0], b[1], b[2]
    o = uint64(own)
    s0, s1, s2 = uint64(ST[0]), uint64(ST[1]), uint64(ST[2])
    R0, R1, R2 = RS
    I0, I1, I2 = IR
    smax, umax, e = 0, 0, 0.0
    for c in range(uint64(c0), uint64(c1)):
        xn, yn, zn = bx[o + c], by[o + c], bz[o + c]
        S = (0.0, 0.0, 0.0, 0.0)
        S, u0, t0 = _by_row(S, bx, by, bz, s0 + c, xn, yn, zn, R0, I0)
        S, u1, t1 = _by_row(S, bx, by, bz, s1 + c, xn, yn, zn, R1, I1)
        S, u2, t2 = _by_row(S, bx, by, bz, s2 + c, xn, yn, zn, R2, I2)
        k = uint64(3) * c
        F[k] += scale * S[0]
        F[k + uint64(1)] += scale * S[1]
        F[k + uint64(2)] += scale * S[2]
        e += S[3]
        umax = _keep_max(umax, _bits(_mx(_mx(u0, u1), u2)))
        smax = _keep_max(smax, _bits(_mx(_mx(t0, t1), t2)))
    return _float(smax), _float(umax), e


@njit(fastmath=FASTMATH, error_model="numpy", cache=True)
def _cols3_bond(b, own, ST, rest, RQ, F, scale, c0, c1):  # pragma: no cover - numba
    """:func:`_cols3_row` with a rest length per bond."""
    bx, by, bz = b[0], b[1], b[2]
    o = uint64(own)
    s0, s1, s2 = uint64(ST[0]), uint64(ST[1]), uint64(ST[2])
    q0, q1, q2 = uint64(RQ[0]), uint64(RQ[1]), uint64(RQ[2])
    smax, umax, e = 0, 0, 0.0
    for c in range(uint64(c0), uint64(c1)):
        xn, yn, zn = bx[o + c], by[o + c], bz[o + c]
        S = (0.0, 0.0, 0.0, 0.0)
        S, u0, t0 = _by_bond(S, bx, by, bz, s0 + c, xn, yn, zn, rest, q0 + c)
        S, u1, t1 = _by_bond(S, bx, by, bz, s1 + c, xn, yn, zn, rest, q1 + c)
        S, u2, t2 = _by_bond(S, bx, by, bz, s2 + c, xn, yn, zn, rest, q2 + c)
        k = uint64(3) * c
        F[k] += scale * S[0]
        F[k + uint64(1)] += scale * S[1]
        F[k + uint64(2)] += scale * S[2]
        e += S[3]
        umax = _keep_max(umax, _bits(_mx(_mx(u0, u1), u2)))
        smax = _keep_max(smax, _bits(_mx(_mx(t0, t1), t2)))
    return _float(smax), _float(umax), e


@njit(cache=True)
def _load_row(pos, cellx, nx, ny, layers, periodic, r, buf):  # pragma: no cover - numba
    """Row r of every layer into slot r mod 3 of the rolling buffer, ghost columns included.

    buf[a, (slot·layers + k)·(nx + 2) + 1 + c] is coordinate a of atom (k, r, c);
    the ghosts at c = −1 and nx are the periodic images x_{nx−1} − c and x_0 + c.
    """
    w = nx + 2
    flat = pos.reshape(-1)
    for k in range(layers):
        n0 = (k * ny + r) * nx
        b0 = ((r % 3) * layers + k) * w
        src = flat[3 * n0:3 * (n0 + nx)]
        bx, by = buf[0, b0 + 1:b0 + 1 + nx], buf[1, b0 + 1:b0 + 1 + nx]
        bz = buf[2, b0 + 1:b0 + 1 + nx]
        for c in range(uint64(nx)):  # unsigned: no wraparound test, so LLVM vectorises
            q = uint64(3) * c
            bx[c] = src[q]
            by[c] = src[q + uint64(1)]
            bz[c] = src[q + uint64(2)]
        for a in range(3):
            if periodic:
                buf[a, b0] = pos[n0 + nx - 1, a] - cellx[a]
                buf[a, b0 + nx + 1] = pos[n0, a] + cellx[a]
            else:
                buf[a, b0] = buf[a, b0 + 1]
                buf[a, b0 + nx + 1] = buf[a, b0 + nx]


@njit(cache=True)
def _row_setup(k, r, nx, ny, layers, rest, width, st, rs, ir):  # pragma: no cover - numba
    """Neighbours of row (k, r): buffer starts st[t], rest rs[t] (value or table start), ir[t].

    A missing neighbour is the atom itself (u = 0) with rest 0, so it adds nothing.
    """
    w = nx + 2
    own = ((r % 3) * layers + k) * w + 1
    zero = len(rest) - width  # the table ends with a row of zeros
    for t in range(12):
        k2, r2, o, tab, kt, rt, dt, ot = neighbour(k, r, t, ny, layers)
        if k2 < 0:
            st[t], rs[t], ir[t] = own, zero, 0.0
        else:
            st[t] = ((r2 % 3) * layers + k2) * w + 1 + o
            rs[t] = rest_index(tab, kt, rt, dt, ny, layers, width) + (0 if width == 1 else 1 + ot)
            ir[t] = 1.0 / rest[rs[t]] if width == 1 else 0.0
    return own


@njit(cache=True)
def _row(buf, rest, width, k, r, nx, ny, layers, F, scale, c0, c1, st, rs,
         ir):  # pragma: no cover - numba
    """The stencil over columns c0…c1−1 of row (k, r), forces into F.

    Returns (``max |u|²/r²``, ``max |u|²``, Σ d² over the bond ends).
    """
    own = _row_setup(k, r, nx, ny, layers, rest, width, st, rs, ir)
    u = 6 if k + 1 < layers else 9  # the layer above or, for the top layer, the one below
    S9 = (st[0], st[1], st[2], st[3], st[4], st[5], st[u], st[u + 1], st[u + 2])
    if width > 1:
        R9 = (rs[0], rs[1], rs[2], rs[3], rs[4], rs[5], rs[u], rs[u + 1], rs[u + 2])
        s2, u2, e = _cols9_bond(buf, own, S9, rest, R9, F, scale, c0, c1)
    else:
        V9 = (rest[rs[0]], rest[rs[1]], rest[rs[2]], rest[rs[3]], rest[rs[4]], rest[rs[5]],
              rest[rs[u]], rest[rs[u + 1]], rest[rs[u + 2]])
        I9 = (ir[0], ir[1], ir[2], ir[3], ir[4], ir[5], ir[u], ir[u + 1], ir[u + 2])
        s2, u2, e = _cols9_row(buf, own, S9, V9, I9, F, scale, c0, c1)
    if 0 < k < layers - 1:  # a middle layer: the layer below too
        S3 = (st[9], st[10], st[11])
        if width > 1:
            t2, v2, f = _cols3_bond(buf, own, S3, rest, (rs[9], rs[10], rs[11]), F, scale, c0,
                                    c1)
        else:
            t2, v2, f = _cols3_row(buf, own, S3, (rest[rs[9]], rest[rs[10]], rest[rs[11]]),
                                   (ir[9], ir[10], ir[11]), F, scale, c0, c1)
        s2, u2, e = max(s2, t2), max(u2, v2), e + f
    return s2, u2, e


@njit(cache=True)
def stencil_rows(pos, cellx, nx, ny, layers, periodic, rest, width, scale, forces, buf, r0, r1,
                 out):  # pragma: no cover - numba
    """Rows r0…r1−1 of every layer: forces ×scale.

    out[0] += Σ d² over the bond ends of these atoms (2× their share of Σ_b d²),
    out[1] = max(out[1], ``max |u|²/r²``), out[2] = max(out[2], ``max |u|²`` over the
    columns the stencil takes: all of them when periodic, 1…nx−2 otherwise).
    No nearest image: valid while every ``|u| < |cell[0]|/2``, which
    ``out[2] < |cell[0]|²/4`` shows. The free ends of a sheet that is not
    periodic (columns 0 and nx − 1) go by :func:`atom_sums`.

    Parameters
    ----------
    pos : numpy.ndarray
        float64 positions (N, 3), ordered (layer, row, column), in units of a.
    cellx : numpy.ndarray
        float64 (3,): the period vector ``cell[0]`` (zeros when not periodic).
    nx, ny, layers : int
        Columns, rows and layers.
    periodic : bool
        Whether the sheet is periodic in x.
    rest : numpy.ndarray
        The flat table of squared rest lengths r_b² (a²) of
        :mod:`aseleaf.kernels.grid`.
    width : int
        Entries of ``rest`` per (layer, row, direction): 1 or nx + 2.
    scale : float
        Factor of the forces: 2𝒦/a gives F_i = −∂E/∂x_i of Eq. `energy2`.
    forces : numpy.ndarray
        float64 (N, 3), C-contiguous; the rows r0…r1−1 of every layer are
        overwritten.
    buf : numpy.ndarray
        float64 scratch (3, 3·layers·(nx + 2)): the rolling buffer of three
        rows.
    r0, r1 : int
        The rows to do, 0 ≤ r0 < r1 ≤ ny.
    out : numpy.ndarray
        float64 (3,), updated in place as above (zero it first).

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> lat, f, out = atoms.calc.lattice, np.empty((96, 3)), np.zeros(3)
    >>> stencil_rows(atoms.positions * 1.01, np.zeros(3), 12, 4, 2, False, lat.rest,
    ...              lat.width, 2.0, f, np.empty((3, 3 * 2 * 14)), 0, 4, out)
    >>> round(float(out[1]), 4)
    1.0201
    """
    c0, c1 = (0, nx) if periodic else (1, nx - 1)
    st = np.empty(12, dtype=np.int64)
    rs = np.empty(12, dtype=np.int64)
    ir = np.empty(12)
    no_virial = np.empty(0)
    flat = forces.reshape(-1)
    if r0 > 0:
        _load_row(pos, cellx, nx, ny, layers, periodic, r0 - 1, buf)
    _load_row(pos, cellx, nx, ny, layers, periodic, r0, buf)
    total, smax, umax = 0.0, 0.0, 0.0
    for r in range(r0, r1):
        if r + 1 < ny:
            _load_row(pos, cellx, nx, ny, layers, periodic, r + 1, buf)
        for k in range(layers):
            n0 = (k * ny + r) * nx
            s2, u2, e = _row(buf, rest, width, k, r, nx, ny, layers, flat[3 * n0:3 * (n0 + nx)],
                             scale, c0, c1, st, rs, ir)
            smax, umax, total = max(smax, s2), max(umax, u2), total + e
            if not periodic:
                for c in (0, nx - 1):
                    fx, fy, fz, ee, s2 = atom_sums(pos, cellx, nx, ny, layers, periodic, rest,
                                                   width, k, r, c, no_virial)
                    forces[n0 + c, 0] = scale * fx
                    forces[n0 + c, 1] = scale * fy
                    forces[n0 + c, 2] = scale * fz
                    smax, total = max(smax, s2), total + ee
    out[0] += total
    out[1] = max(out[1], smax)
    out[2] = max(out[2], umax)


@njit(parallel=True, cache=True)
def stencil_parallel(pos, cellx, nx, ny, layers, periodic, rest, width, scale, forces, buf_t,
                     out_t):  # pragma: no cover - numba
    """:func:`stencil_rows` on len(buf_t) blocks of rows at once, one per thread.

    Block t is rows ``t·ny // nt`` … ``(t + 1)·ny // nt − 1`` (nt = len(buf_t)).

    Parameters
    ----------
    pos : numpy.ndarray
        float64 positions (N, 3), ordered (layer, row, column), in units of a.
    cellx : numpy.ndarray
        float64 (3,): the period vector ``cell[0]`` (zeros when not periodic).
    nx, ny, layers : int
        Columns, rows and layers.
    periodic : bool
        Whether the sheet is periodic in x.
    rest : numpy.ndarray
        The flat table of squared rest lengths r_b² (a²) of
        :mod:`aseleaf.kernels.grid`.
    width : int
        Entries of ``rest`` per (layer, row, direction): 1 or nx + 2.
    scale : float
        Factor of the forces (2𝒦/a).
    forces : numpy.ndarray
        float64 (N, 3), overwritten.
    buf_t : numpy.ndarray
        float64 (nt, 3, 3·layers·(nx + 2)): one rolling buffer per block.
    out_t : numpy.ndarray
        float64 (nt, 3), zeroed by the caller: the ``out`` of each block
        (:func:`stencil_rows`); the caller sums column 0 and takes the max of
        columns 1 and 2.
    """
    nt = buf_t.shape[0]
    for t in prange(nt):
        r0 = t * ny // nt
        r1 = (t + 1) * ny // nt
        if r1 > r0:
            stencil_rows(pos, cellx, nx, ny, layers, periodic, rest, width, scale, forces,
                         buf_t[t], r0, r1, out_t[t])


@njit(cache=True)
def virial(pos, forces, cellx, nx, ny, layers, periodic, rest, width, scale,
           vir):  # pragma: no cover - numba
    """Σ_b g_b ⊗ u_b (g_b = scale·d_b u_b) from the forces: −Σ_i F_i ⊗ x_i + Σ_seam s g ⊗ c.

    With u_b = x_j + s_b c − x_i and F_i = Σ ±g_b, Σ_b g_b ⊗ (x_j − x_i) = −Σ_i F_i ⊗ x_i;
    positions are taken about their mean (ΣF = 0) to keep the sum's rounding
    small. Only the bonds across the seam (s ≠ 0) need evaluating. Into vir
    (xx, yy, zz, yz, xz, xy), no nearest image (as :func:`stencil_rows`).

    Parameters
    ----------
    pos : numpy.ndarray
        float64 positions (N, 3) the forces were computed at.
    forces : numpy.ndarray
        float64 (N, 3): the stencil's forces at ``pos`` (×scale).
    cellx : numpy.ndarray
        float64 (3,): the period vector c = ``cell[0]``.
    nx, ny, layers : int
        Columns, rows and layers.
    periodic : bool
        Whether the sheet is periodic in x (only then are seam bonds added).
    rest : numpy.ndarray
        The flat table of squared rest lengths (:mod:`aseleaf.kernels.grid`).
    width : int
        Entries of ``rest`` per (layer, row, direction): 1 or nx + 2.
    scale : float
        The factor the forces were computed with.
    vir : numpy.ndarray
        float64 (6,), overwritten with the symmetrised sum.
    """
    n = len(pos)
    m0 = m1 = m2 = 0.0
    for i in range(n):
        m0 += pos[i, 0]
        m1 += pos[i, 1]
        m2 += pos[i, 2]
    m0, m1, m2 = m0 / n, m1 / n, m2 / n
    w = np.zeros((3, 3))
    for i in range(n):
        x0, x1, x2 = pos[i, 0] - m0, pos[i, 1] - m1, pos[i, 2] - m2
        for a in range(3):
            f = forces[i, a]
            w[a, 0] -= f * x0
            w[a, 1] -= f * x1
            w[a, 2] -= f * x2
    if periodic:
        _seam_virial(pos, cellx, nx, ny, layers, rest, width, scale, w)
    vir[0], vir[1], vir[2] = w[0, 0], w[1, 1], w[2, 2]
    vir[3], vir[4], vir[5] = 0.5 * (w[1, 2] + w[2, 1]), 0.5 * (w[0, 2] + w[2, 0]), 0.5 * (
        w[0, 1] + w[1, 0])


@njit(cache=True)
def _seam_virial(pos, cellx, nx, ny, layers, rest, width, scale, w):  # pragma: no cover - numba
    """w += Σ over the bonds across the seam of s_b g_b ⊗ c."""
    for k in range(layers):
        for r in range(ny):
            for d in range(6):
                k2, r2, o = forward(k, r, d, ny, layers)
                if k2 < 0 or o == 0:
                    continue
                c = nx - 1 if o > 0 else 0
                s = 1 if o > 0 else -1
                i = (k * ny + r) * nx + c
                j = (k2 * ny + r2) * nx + c + o - s * nx
                at = rest_index(0 if d < 3 else 1, k, r, d % 3, ny, layers, width)
                r2b = rest[at] if width == 1 else rest[at + 1 + c]
                ux = pos[j, 0] - pos[i, 0] + s * cellx[0]
                uy = pos[j, 1] - pos[i, 1] + s * cellx[1]
                uz = pos[j, 2] - pos[i, 2] + s * cellx[2]
                g = scale * (ux * ux + uy * uy + uz * uz - r2b)
                for a in range(3):
                    for bb in range(3):
                        w[a, bb] += s * g * (ux, uy, uz)[a] * cellx[bb]
