"""Numba kernels for Eq. `energy2`, E = 𝒦/(2a) Σ_b (|u_b|² − r_b²)².

Two race-free parallel passes:

1. over bonds: u_b = x_j + n_b·c − x_i (c = cell[0] of an x-periodic cell,
   zero otherwise), d_b = |u_b|² − r_b², energy Σ d_b² and virial
   Σ d_b u_b ⊗ u_b as reductions;
2. over atoms, through a CSR list of each atom's bonds: F_n = (2𝒦/a) Σ d_b v,
   v = x_m + s·c − x_n pointing from atom n to its partner m, and the per-atom
   energy ½ Σ 𝒦/(2a) d_b².

A bond vector is taken as the nearest image along c, so moving an atom by a
whole period (e.g. ``atoms.wrap()``) leaves the energy unchanged; the stored
shifts n_b make that correction zero for an unwrapped sheet.

Each thread writes only its own bonds' d_b and its own atoms' forces.
:func:`energy_forces_numpy` is the plain NumPy version the benchmark compares to.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(inline="always", cache=True)
def _nearest_image(ux, uy, uz, cellx_3, cc):  # pragma: no cover - numba
    if cc > 0.0:
        n = np.round((ux * cellx_3[0] + uy * cellx_3[1] + uz * cellx_3[2]) / cc)
        ux -= n * cellx_3[0]
        uy -= n * cellx_3[1]
        uz -= n * cellx_3[2]
    return ux, uy, uz


@njit(parallel=True, cache=True)
def bond_pass(pos_i3, cellx_3, i_b, j_b, shift_b, rest2_b, d_b):  # pragma: no cover - numba
    energy = 0.0
    vxx = vyy = vzz = vyz = vxz = vxy = 0.0
    cc = cellx_3[0] ** 2 + cellx_3[1] ** 2 + cellx_3[2] ** 2
    for b in prange(len(i_b)):
        i, j, s = i_b[b], j_b[b], shift_b[b]
        ux, uy, uz = _nearest_image(pos_i3[j, 0] - pos_i3[i, 0] + s * cellx_3[0],
                                    pos_i3[j, 1] - pos_i3[i, 1] + s * cellx_3[1],
                                    pos_i3[j, 2] - pos_i3[i, 2] + s * cellx_3[2], cellx_3, cc)
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        d_b[b] = d
        energy += d * d
        vxx += d * ux * ux
        vyy += d * uy * uy
        vzz += d * uz * uz
        vyz += d * uy * uz
        vxz += d * ux * uz
        vxy += d * ux * uy
    return energy, np.array([vxx, vyy, vzz, vyz, vxz, vxy])


@njit(parallel=True, cache=True)
def atom_pass(pos_i3, cellx_3, ptr_i, nbr_k, bond_k, shift_k, d_b, forces_i3,
              energies_i):  # pragma: no cover - numba
    cc = cellx_3[0] ** 2 + cellx_3[1] ** 2 + cellx_3[2] ** 2
    for n in prange(len(ptr_i) - 1):
        fx = fy = fz = e = 0.0
        for k in range(ptr_i[n], ptr_i[n + 1]):
            m, s, d = nbr_k[k], shift_k[k], d_b[bond_k[k]]
            vx, vy, vz = _nearest_image(pos_i3[m, 0] + s * cellx_3[0] - pos_i3[n, 0],
                                        pos_i3[m, 1] + s * cellx_3[1] - pos_i3[n, 1],
                                        pos_i3[m, 2] + s * cellx_3[2] - pos_i3[n, 2],
                                        cellx_3, cc)
            fx += d * vx
            fy += d * vy
            fz += d * vz
            e += d * d
        forces_i3[n, 0] = fx
        forces_i3[n, 1] = fy
        forces_i3[n, 2] = fz
        energies_i[n] = e


def bond_csr(n_atoms: int, i_b: np.ndarray, j_b: np.ndarray, shift_b: np.ndarray):
    """Per-atom bond lists: (ptr_i, nbr_k, bond_k, shift_k), both ends of every bond.

    For atom n the entry k names its partner m = nbr_k[k], the bond, and the
    shift s with which the partner is seen from n (+n_b from i, −n_b from j).
    """
    n_b = len(i_b)
    owner_k = np.concatenate([i_b, j_b])
    order = np.argsort(owner_k, kind="stable")
    nbr_k = np.concatenate([j_b, i_b])[order].astype(np.int32)
    bond_k = np.concatenate([np.arange(n_b), np.arange(n_b)])[order].astype(np.int32)
    shift_k = np.concatenate([shift_b, -shift_b])[order].astype(np.int8)
    ptr_i = np.zeros(n_atoms + 1, dtype=np.int64)
    np.cumsum(np.bincount(owner_k, minlength=n_atoms), out=ptr_i[1:])
    return ptr_i, nbr_k, bond_k, shift_k


def energy_forces_numpy(pos_i3, cellx_3, i_b, j_b, shift_b, rest2_b, K=1.0, a=1.0):
    """Plain NumPy Eq. `energy2`: (energy, forces_i3, virial_6), the benchmark's baseline."""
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
