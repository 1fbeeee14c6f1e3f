"""Continuum limit of the lattice energy and the strip energies: Secs. IV and IX.

* :func:`strain` is Eq. `strain`, ε = ½(FᵀF − g).
* :func:`energy_density` is Eq. `continuum_energy` per atom, for two stacked
  triangular layers (bond along x, upper layer shifted by +a/√3 along y).
* :func:`dominanta_energy`, :func:`dominant_energy` and :func:`min1_energy` are
  Eqs. `dominanta`, `dominant` and `MIN1`, the bending energy of a strip whose
  edge follows the frame r̂1, r̂2, r̂3 with bending rate φ̇ and torsion ψ̇.

Energies are in units of 𝒦a³ when 𝒦 = a = 1 (docs/conventions.md, "Units").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import simpson

from .errors import InputError

#: The strip of Fig. `strip_comparison`: length L, radius R = L/π, width w = 11√(3/4) a.
PAPER_L = 200.0
PAPER_R = 200.0 / np.pi
PAPER_W = 11.0 * np.sqrt(0.75)


def two_layer_thickness(a: float = 1.0) -> float:
    """Spacing t of the two stacked layers, t² = 2a²/3 (the t of Eq. `dominant`).

    Parameters
    ----------
    a : float
        The nearest-neighbour distance.

    Returns
    -------
    float
        t = a√(2/3).

    Examples
    --------
    >>> print(two_layer_thickness())
    0.81650
    """
    return float(np.sqrt(2.0 / 3.0) * a)


#: t for a = 1, as used for the paper's 1.3571 and 1.3557.
PAPER_T = two_layer_thickness(1.0)


def _square3(name: str, m: np.ndarray) -> np.ndarray:
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        raise InputError(f"{name} must have shape (..., 3, 3), got {m.shape}")
    return m


def strain(F: ArrayLike, g: ArrayLike) -> np.ndarray:
    """Eq. `strain`: ε_αβ = ½(Σ_γ F_γα F_γβ − g_αβ), with F_γα = ∂u^γ/∂r_α.

    Parameters
    ----------
    F : array_like
        (..., 3, 3) deformation gradients.
    g : array_like
        The metric, (3, 3) or broadcasting against ``F``.

    Returns
    -------
    numpy.ndarray
        (..., 3, 3) strains ε.

    Raises
    ------
    InputError
        For arrays that are not (..., 3, 3).

    Examples
    --------
    >>> print(strain(np.eye(3), np.eye(3)).max())     # at rest
    0.0
    """
    F_n33 = _square3("F", np.asarray(F, dtype=float))
    g_n33 = _square3("g", np.asarray(g, dtype=float))
    return 0.5 * (np.einsum("...ga,...gb->...ab", F_n33, F_n33) - g_n33)


def energy_density(eps: ArrayLike, K: float = 1.0, a: float = 1.0) -> np.ndarray:
    """Eq. `continuum_energy` per atom: 𝒦a³/24 times the bracket, for strains (..., 3, 3).

    The sign of the 2ε_xy ε_xz term inside the 8√2 bracket is NEGATIVE,
    8√2[ε_yz(ε_yy − ε_xx) − 2ε_xy ε_xz], not "+" as printed: the discrete energy
    gives "−" (docs/paper_notes.md, "continuum_energy: the sign in the 8√2 bracket"),
    and only "−" is invariant under the lattice's 120° rotation about z.
    Only the symmetric part of ``eps`` is used.

    Parameters
    ----------
    eps : array_like
        (..., 3, 3) strains (Eq. `strain`).
    K, a : float
        The modulus 𝒦 and the nearest-neighbour distance.

    Returns
    -------
    numpy.ndarray
        (...) energies per atom, in 𝒦a³.
    """
    e_n33 = _square3("eps", np.asarray(eps, dtype=float))
    e_n33 = 0.5 * (e_n33 + np.swapaxes(e_n33, -1, -2))
    xx, yy, zz = e_n33[..., 0, 0], e_n33[..., 1, 1], e_n33[..., 2, 2]
    xy, xz, yz = e_n33[..., 0, 1], e_n33[..., 0, 2], e_n33[..., 1, 2]
    bracket = (
        19.0 * (xx + yy) ** 2
        + 38.0 * (xx**2 + yy**2 + 2.0 * xy**2)
        + 32.0 * zz**2
        + 16.0 * (yy + xx) * zz
        + 32.0 * (yz**2 + xz**2)
        + 8.0 * np.sqrt(2.0) * (yz * (yy - xx) - 2.0 * xy * xz)
    )
    return K * a**3 / 24.0 * bracket


def _samples(phidot: ArrayLike, psidot: ArrayLike, theta: ArrayLike):
    phi_n = np.asarray(phidot, dtype=float)
    psi_n = np.asarray(psidot, dtype=float)
    theta_n = np.asarray(theta, dtype=float)
    if theta_n.ndim != 1 or theta_n.size < 3:
        raise InputError(f"theta must be a 1-d grid of >= 3 angles, got shape {theta_n.shape}")
    for name, arr in (("phidot", phi_n), ("psidot", psi_n)):
        if arr.shape != theta_n.shape:
            raise InputError(f"{name} has shape {arr.shape}; it must match theta {theta_n.shape}")
    return phi_n, psi_n, theta_n


def min1_energy(
    phidot: ArrayLike, psidot: ArrayLike, theta: ArrayLike, C1: float = 2.0, C2: float = 3.0
) -> float:
    """Eq. `MIN1`: ∫ dθ (C1/2 φ̇² + C2/2 ψ̇²), by Simpson's rule on the grid ``theta``.

    Parameters
    ----------
    phidot, psidot : array_like
        The bending and twisting rates φ̇, ψ̇ sampled on ``theta``.
    theta : array_like
        A 1-D grid of ≥ 3 angles (Simpson's rule).
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).

    Returns
    -------
    float
        E_MIN1.

    Examples
    --------
    Constant bending ω = √3 over half a turn:

    >>> theta = np.linspace(0, np.pi, 101)
    >>> print(min1_energy(np.full(101, 3 ** 0.5), np.zeros(101), theta))
    9.42478
    """
    phi_n, psi_n, theta_n = _samples(phidot, psidot, theta)
    return float(simpson(0.5 * C1 * phi_n**2 + 0.5 * C2 * psi_n**2, x=theta_n))


def strip_energy_scale(t: float, w: float, R: float, K: float = 1.0, a: float = 1.0) -> float:
    """2𝒦a t²w/(√3 R): Eq. `dominant` in 𝒦a³ equals this times E_MIN1 with C1 = 2, C2 = 3.

    Parameters
    ----------
    t, w, R : float
        The thickness, width and bending radius (R > 0), in units of a.
    K, a : float
        The modulus 𝒦 and the nearest-neighbour distance.

    Returns
    -------
    float
        The scale, in 𝒦a³.
    """
    if not R > 0:
        raise InputError(f"R must be positive, got {R!r}")
    return float(2.0 * K * a * t**2 * w / (np.sqrt(3.0) * R))


def dominanta_energy(
    phidot: ArrayLike,
    psidot: ArrayLike,
    theta: ArrayLike,
    g0: float,
    t: float,
    w: float,
    R: float,
    K: float = 1.0,
    a: float = 1.0,
) -> float:
    """Eq. `dominanta`: 𝒦 a t² w/R² ∫ dx (3g0ψ̇² + 2g0²φ̇²)/√3.

    x is related to θ by Eq. `angle_relation`, √g0 x = Rθ, so dx = R dθ/√g0;
    the prefactor's L and the 1/L of the mean cancel.

    Parameters
    ----------
    phidot, psidot : array_like
        The bending and twisting rates φ̇, ψ̇ sampled on ``theta``.
    theta : array_like
        A 1-D grid of ≥ 3 angles (Simpson's rule).
    g0 : float
        g0 > 0 of the stretched metric (Eq. `linear_metric`).
    t, w, R : float
        The thickness, width and bending radius (R > 0).
    K, a : float
        The modulus 𝒦 and the nearest-neighbour distance.

    Returns
    -------
    float
        The energy, in 𝒦a³.

    Raises
    ------
    InputError
        For g0 ≤ 0, R ≤ 0 or samples that do not match ``theta``.
    """
    if not g0 > 0:
        raise InputError(f"g0 must be positive, got {g0!r}")
    if not R > 0:
        raise InputError(f"R must be positive, got {R!r}")
    phi_n, psi_n, theta_n = _samples(phidot, psidot, theta)
    integrand_n = (3.0 * g0 * psi_n**2 + 2.0 * g0**2 * phi_n**2) / np.sqrt(3.0)
    x_n = R * theta_n / np.sqrt(g0)
    return float(K * a * t**2 * w / R**2 * simpson(integrand_n, x=x_n))


def dominant_energy(
    phidot: ArrayLike,
    psidot: ArrayLike,
    theta: ArrayLike,
    t: float,
    w: float,
    R: float,
    K: float = 1.0,
    a: float = 1.0,
) -> float:
    """Eq. `dominant`: 𝒦 a t² w/R² ∫ dx (3ψ̇² + 2φ̇²)/√3 with x the material coordinate, dx = R dθ.

    This is the paper's numerical convention (g0 set to 1 in Eq. `dominanta`);
    it equals ``strip_energy_scale(t, w, R) * min1_energy(..., C1=2, C2=3)``.

    Parameters
    ----------
    phidot, psidot : array_like
        The bending and twisting rates φ̇, ψ̇ sampled on ``theta``.
    theta : array_like
        A 1-D grid of ≥ 3 angles (Simpson's rule).
    t, w, R, K, a : float
        As for :func:`dominanta_energy`.

    Returns
    -------
    float
        The energy, in 𝒦a³.
    """
    return dominanta_energy(phidot, psidot, theta, 1.0, t, w, R, K=K, a=a)
