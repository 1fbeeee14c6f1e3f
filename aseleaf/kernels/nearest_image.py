"""Eq. `energy2` with the nearest image on every bond: the fallback and the reference.

:func:`generic` (Numba) goes atom by atom, each summing its force over its
(at most 12) bonds, each bond taken to its nearest image along cell[0]
(:func:`nearest_bond`); the calculator uses it where the stencil of
:mod:`aseleaf.kernels.stencil` cannot go (a bond as long as half the period
after unwrapping) and for per-atom energies. :func:`energy_forces_numpy` is
the same sum in plain NumPy over the bond arrays (i_b, j_b, shift_b,
rest2_b): the reference the kernels are tested against, and a baseline.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .grid import neighbour, rest_index

__all__ = ["nearest_bond", "atom_sums", "generic", "energy_forces_numpy"]


@njit(cache=True, inline="always")
def nearest_bond(pos, cellx, cc, i, j, s):  # pragma: no cover - numba
    """The bond vector u = x_j + s·c − x_i, taken to its nearest image along c.

    Parameters
    ----------
    pos : numpy.ndarray
        float64 positions (N, 3).
    cellx : numpy.ndarray
        float64 (3,): the period vector c = ``cell[0]``.
    cc : float
        c·c; 0 for no period (no image is taken).
    i, j : int
        The bond's atoms.
    s : int
        The bond's period shift (−1, 0, +1).

    Returns
    -------
    tuple of float
        (ux, uy, uz), u less the whole number of periods ``round(u·c/cc)``.

    Examples
    --------
    >>> import numpy as np
    >>> pos = np.array([[0.0, 0, 0], [9.5, 0, 0]])
    >>> nearest_bond(pos, np.array([10.0, 0, 0]), 100.0, 0, 1, 0)
    (-0.5, 0.0, 0.0)
    """
    ux = pos[j, 0] - pos[i, 0] + s * cellx[0]
    uy = pos[j, 1] - pos[i, 1] + s * cellx[1]
    uz = pos[j, 2] - pos[i, 2] + s * cellx[2]
    if cc > 0.0:
        w = np.round((ux * cellx[0] + uy * cellx[1] + uz * cellx[2]) / cc)
        ux -= w * cellx[0]
        uy -= w * cellx[1]
        uz -= w * cellx[2]
    return ux, uy, uz


@njit(cache=True)
def atom_sums(pos, cellx, nx, ny, layers, periodic, rest, width, k, r, c,
              vir):  # pragma: no cover - numba
    """The sums of atom (k, r, c) over its (at most 12) bonds, nearest image on each.

    With d = ``|u|² − r²`` for each bond vector u from the atom (Eq. `energy2`).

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
    k, r, c : int
        The atom: layer, row, column.
    vir : numpy.ndarray
        float64 (6,) to which Σ d u⊗u over these bonds is added
        (xx, yy, zz, yz, xz, xy), or empty (size 0) for none.

    Returns
    -------
    tuple of float
        (fx, fy, fz, ee, smax): Σ d u (the force on the atom over 2𝒦/a),
        Σ d², and the largest stretch ``|u|²/r²``.
    """
    cc = cellx[0] * cellx[0] + cellx[1] * cellx[1] + cellx[2] * cellx[2]
    n = (k * ny + r) * nx + c
    fx = fy = fz = ee = smax = 0.0
    for t in range(12):
        k2, r2, o, tab, kt, rt, dt, ot = neighbour(k, r, t, ny, layers)
        if k2 < 0:
            continue
        c2, ct, s = c + o, (c + ot) % nx, 0
        if c2 < 0 or c2 >= nx:
            if not periodic:
                continue
            s = -1 if c2 < 0 else 1
            c2 -= s * nx
        m = (k2 * ny + r2) * nx + c2
        ux, uy, uz = nearest_bond(pos, cellx, cc, n, m, s)
        uu = ux * ux + uy * uy + uz * uz
        at = rest_index(tab, kt, rt, dt, ny, layers, width)
        r2b = rest[at] if width == 1 else rest[at + 1 + ct]
        d = uu - r2b
        fx += d * ux
        fy += d * uy
        fz += d * uz
        ee += d * d
        smax = max(smax, uu / r2b)
        if vir.size > 0:
            vir[0] += d * ux * ux
            vir[1] += d * uy * uy
            vir[2] += d * uz * uz
            vir[3] += d * uy * uz
            vir[4] += d * ux * uz
            vir[5] += d * ux * uy
    return fx, fy, fz, ee, smax


@njit(cache=True)
def generic(pos, cellx, nx, ny, layers, periodic, rest, width, scale, escale, forces, energies,
            vir):  # pragma: no cover - numba
    """Eq. `energy2`'s forces for every atom by :func:`atom_sums`, nearest image on every bond.

    The fallback for sheets the stencil cannot take, and the per-atom energies.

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
        Factor of the forces: 2𝒦/a gives F_i = −∂E/∂x_i in 𝒦a².
    escale : float
        Factor of each atom's Σ d²: 𝒦/(4a) gives its half-share of its bonds'
        energy, in 𝒦a³.
    forces : numpy.ndarray
        float64 (N, 3), filled in place with scale·Σ d u.
    energies : numpy.ndarray
        float64 (N,) filled with escale·Σ d², or empty (size 0) to skip.
    vir : numpy.ndarray
        float64 (6,) to which Σ over bond ends of d u⊗u (i.e. 2 Σ_b d u⊗u) is
        added, or empty.

    Returns
    -------
    tuple of float
        (Σ_b d², max ``|u|²/r²``): the energy is 𝒦/(2a) times the first.

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> lat, f = atoms.calc.lattice, np.empty((96, 3))
    >>> pos = atoms.positions * 1.01
    >>> sum_d2, stretch2 = generic(pos, np.zeros(3), 12, 4, 2, False, lat.rest, lat.width,
    ...                            2.0, 0.25, f, np.empty(0), np.empty(0))
    >>> round(stretch2, 4)
    1.0201
    >>> atoms.positions = pos
    >>> bool(np.isclose(sum_d2 / 2, atoms.get_potential_energy()))  # E = 𝒦/(2a) Σ_b d²
    True
    """
    total = smax = 0.0
    for k in range(layers):
        for r in range(ny):
            for c in range(nx):
                fx, fy, fz, ee, s2 = atom_sums(pos, cellx, nx, ny, layers, periodic, rest,
                                               width, k, r, c, vir)
                n = (k * ny + r) * nx + c
                forces[n, 0] = scale * fx
                forces[n, 1] = scale * fy
                forces[n, 2] = scale * fz
                if energies.size > 0:
                    energies[n] = escale * ee
                total += ee
                smax = max(smax, s2)
    return 0.5 * total, smax


def energy_forces_numpy(pos_i3, cellx_3, i_b, j_b, shift_b, rest2_b, K=1.0, a=1.0):
    """Eq. `energy2` in plain NumPy over the bond arrays: the reference and baseline.

    E = 𝒦/(2a) Σ_b (``|u_b|²`` − r_b²)², bond vectors u_b = x_j + n_b·c − x_i,
    then the nearest image along c.

    Parameters
    ----------
    pos_i3 : numpy.ndarray
        Positions (N, 3), in units of a.
    cellx_3 : numpy.ndarray
        The period vector ``cell[0]`` (3,), zeros when not periodic.
    i_b, j_b : numpy.ndarray
        int (B,): each bond's atoms.
    shift_b : numpy.ndarray
        int (B,): each bond's period shift n_b.
    rest2_b : numpy.ndarray
        float (B,): squared rest lengths r_b².
    K : float, default 1.0
        The modulus 𝒦.
    a : float, default 1.0
        The lattice spacing.

    Returns
    -------
    energy : float
        E, in 𝒦a³.
    forces_i3 : numpy.ndarray
        (N, 3): F_i = −∂E/∂x_i.
    virial_6 : numpy.ndarray
        (6,): Σ_b (∂E/∂u_b) ⊗ u_b as (xx, yy, zz, yz, xz, xy).

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> atoms.positions *= 1.01
    >>> lat = atoms.calc.lattice
    >>> e, f_i3, v_6 = energy_forces_numpy(atoms.positions, np.zeros(3), lat.i_b, lat.j_b,
    ...                                    lat.shift_b, lat.rest2_b)
    >>> bool(np.isclose(e, atoms.get_potential_energy()))
    True
    >>> f_i3.shape, v_6.shape
    ((96, 3), (6,))
    """
    u_b3 = pos_i3[j_b] - pos_i3[i_b] + shift_b[:, None] * cellx_3
    cc = np.dot(cellx_3, cellx_3)
    if cc > 0:
        u_b3 -= np.round(u_b3 @ cellx_3 / cc)[:, None] * cellx_3
    d_b = np.einsum("bk,bk->b", u_b3, u_b3) - rest2_b
    energy = K / (2 * a) * np.dot(d_b, d_b)
    g_b3 = (2 * K / a) * d_b[:, None] * u_b3   # dE/du_b
    n = len(pos_i3)
    forces_i3 = np.empty_like(pos_i3)
    for k in range(3):
        forces_i3[:, k] = (np.bincount(i_b, g_b3[:, k], minlength=n)
                           - np.bincount(j_b, g_b3[:, k], minlength=n))
    v = g_b3.T @ u_b3
    virial_6 = np.array([v[0, 0], v[1, 1], v[2, 2], v[1, 2], v[0, 2], v[0, 1]])
    return energy, forces_i3, virial_6
