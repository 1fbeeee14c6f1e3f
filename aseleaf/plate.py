"""The layered lattice as a plate: its thickness, and its energy split into stretching and bending.

Thickness. Bond b of Eq. `energy2` costs 𝒦/(2a)·q_b², q_b = |u_b|² − r_b². Under
a uniform stretch ε along x, q_b = 2εΔ_x²; bent to curvature κ about y (the
layers kept at their heights), q_b = 2κz̄_bΔ_x², z̄_b the bond's mean height
(Sec. IV). Per lattice site the in-plane bonds of a layer give Σ Δ_x⁴ = 9a⁴/8 and
the bonds to the layer above a⁴/8, so the bending and stretching moduli of L
layers at heights z_k = (k − (L − 1)/2)·√(2/3)a stand in the ratio

.. math:: \\frac{D}{Y} = \\frac{9\\sum_k z_k^2 + \\sum_k \\bar z_k^2}{10L - 1},

z̄_k = (z_k + z_{k+1})/2, and a plate has D/Y = h²/12. :func:`thickness` is the
t with t² ∝ D/Y that is the paper's t = √(2/3)a for two layers
(docs/conventions.md): t(L) = √(2/3)a·√(ρ(L)/ρ(2)), ρ = D/Y. ``tests/test_plate.py``
checks D/Y against the energies of sheets stretched and bent in the lattice.

Energy split. The in-plane bonds of a relaxed sheet come in stacks: the same
bond of every layer. Stack s has q_sk, k = 0..L−1; with ζ_k = k − (L − 1)/2,
q_sk = m_s + d_s ζ_k + r_sk (m_s the mean over the layers, d_s the least-squares
slope through the thickness), and the stack's energy is exactly
𝒦/(2a)·(L m_s² + d_s² Σζ_k² + Σ_k r_sk²): the stretching of the mid-surface, its
bending, and a remainder (zero for two layers). The bonds between layers, which
hold the layers together and shear, are a fourth part (:func:`energy_split`).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError
from .lattice import LAYER_GAP

__all__ = ["moduli_ratio", "thickness", "energy_split", "bond_terms"]


def _check_layers(layers) -> int:
    if not (isinstance(layers, int | np.integer) and layers >= 2):
        raise InputError(f"layers must be a whole number ≥ 2, got {layers!r}")
    return int(layers)


def moduli_ratio(layers: int, a: float = 1.0) -> float:
    """D/Y of ``layers`` layers (the formula of the module docstring), in units of a².

    Parameters
    ----------
    layers : int
        Number of layers L, a whole number ≥ 2.
    a : float, optional
        Lattice spacing (default 1).

    Returns
    -------
    float
        The ratio D/Y of bending to stretching modulus, in a² (a² times the value for a = 1).

    Raises
    ------
    InputError
        If ``layers`` is not a whole number ≥ 2.

    Examples
    --------
    >>> from aseleaf.plate import moduli_ratio
    >>> round(moduli_ratio(2), 4)
    0.1579
    """
    n = _check_layers(layers)
    z_k = (np.arange(n) - 0.5 * (n - 1)) * LAYER_GAP * a
    zbar_k = 0.5 * (z_k[1:] + z_k[:-1])
    return float((9.0 * (z_k**2).sum() + (zbar_k**2).sum()) / (10 * n - 1))


def thickness(layers: int, a: float = 1.0) -> float:
    """Thickness t of ``layers`` layers: t² ∝ D/Y, t(2) = √(2/3)·a (module docstring).

    t(2, 3, 4, 6) = 0.8165, 1.3400, 1.8418, 2.8269 a.

    Parameters
    ----------
    layers : int
        Number of layers L, a whole number ≥ 2.
    a : float, optional
        Lattice spacing (default 1).

    Returns
    -------
    float
        The thickness t, in the units of ``a``.

    Raises
    ------
    InputError
        If ``layers`` is not a whole number ≥ 2.

    Examples
    --------
    >>> from aseleaf.plate import thickness
    >>> round(thickness(3), 4)
    1.34
    """
    return LAYER_GAP * a * math.sqrt(moduli_ratio(layers, a) / moduli_ratio(2, a))


def bond_terms(atoms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q_b, i_b, j_b): |u_b|² − r_b² of every bond of a LeafCalculator sheet, in the
    lattice's bond order, with the bond's atoms.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with a :class:`~aseleaf.calculator.LeafCalculator` attached; its current
        positions are used (periodic bonds shifted by the first cell vector).

    Returns
    -------
    q_b : numpy.ndarray
        Shape (B,): |u_b|² − r_b² of each of the B bonds, in a².
    i_b, j_b : numpy.ndarray
        Shape (B,): the indices of each bond's two atoms.

    Raises
    ------
    InputError
        If ``atoms`` has no LeafCalculator attached.
    """
    from .calculator import LeafCalculator

    calc = getattr(atoms, "calc", None)
    if not isinstance(calc, LeafCalculator):
        raise InputError("the energy split needs Atoms with a LeafCalculator attached")
    lat = calc.lattice
    i_b, j_b, shift_b = lat.i_b, lat.j_b, lat.shift_b
    u_b3 = atoms.positions[j_b] - atoms.positions[i_b]
    u_b3 += shift_b[:, None] * np.asarray(atoms.cell[0])[None, :]
    return (u_b3**2).sum(axis=1) - lat.rest2_b, i_b, j_b


def energy_split(atoms) -> dict[str, float]:
    """Eq. `energy2` of a sheet in four parts (module docstring), in 𝒦a³.

    ``stretching`` (mid-surface), ``bending``, ``remainder`` (in-plane, beyond
    linear through the thickness; 0 for two layers), ``interlayer``; their sum
    is ``total``, the energy without self-contact.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with a :class:`~aseleaf.calculator.LeafCalculator` attached (its ``K``,
        ``sheet.a`` and ``sheet.layers`` parameters are used).

    Returns
    -------
    dict of str to float
        Keys ``stretching``, ``bending``, ``remainder``, ``interlayer`` and ``total``,
        each an energy in 𝒦a³.

    Raises
    ------
    InputError
        If ``atoms`` has no LeafCalculator attached.
    """
    q_b, i_b, j_b = bond_terms(atoms)
    p = atoms.calc.parameters
    scale = p["K"] / (2.0 * p["sheet"].get("a", 1.0))
    layers = int(p["sheet"].get("layers", 2))
    per_layer = len(atoms) // layers
    layer_b, in_plane = i_b // per_layer, (i_b // per_layer) == (j_b // per_layer)
    key_b = (i_b % per_layer).astype(np.int64) * per_layer + j_b % per_layer
    sel = np.flatnonzero(in_plane)
    order = sel[np.lexsort((layer_b[sel], key_b[sel]))]  # stacks, layer by layer in each
    q_sk = q_b[order].reshape(-1, layers)
    zeta_k = np.arange(layers) - 0.5 * (layers - 1)
    m_s = q_sk.mean(axis=1)
    d_s = q_sk @ zeta_k / (zeta_k**2).sum()
    r_sk = q_sk - m_s[:, None] - d_s[:, None] * zeta_k[None, :]
    out = {"stretching": scale * layers * float((m_s**2).sum()),
           "bending": scale * float((zeta_k**2).sum() * (d_s**2).sum()),
           "remainder": scale * float((r_sk**2).sum()),
           "interlayer": scale * float((q_b[~in_plane] ** 2).sum())}
    out["total"] = sum(out.values())
    return out
