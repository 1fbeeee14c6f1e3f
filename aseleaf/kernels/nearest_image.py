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
    """u = x_j + s·c − x_i (c = cellx, cc = c·c), then its nearest image along c (cc > 0)."""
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
    """Atom (k, r, c), nearest image on each bond: (Σ d u, Σ d², max |u|²/r²); virial into vir."""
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
    """Every atom by :func:`atom_sums` (nearest image on every bond): (Σ_b d², max |u|²/r²).

    The fallback for sheets the stencil cannot take. Forces ×scale, per-atom
    Σ d² ×escale into ``energies`` unless empty; ``vir`` (unless empty) +=
    Σ over bond ends of d u⊗u, i.e. 2 Σ_b d u⊗u.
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
    """Plain NumPy Eq. `energy2`: (energy, forces_i3, virial_6), the reference and baseline.

    Bond vectors u_b = x_j + n_b·c − x_i, then the nearest image along c.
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
