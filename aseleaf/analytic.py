"""Analytic strip shapes of Secs. V–VII: a frame r̂1, r̂2, r̂3 bent and twisted along θ.

A strip bent at rate φ̇ about r̂2 and twisted at rate ψ̇ about r̂1 has a frame
obeying Eq. `ode2`; its centre line is l(θ) = R ∫0^θ r̂1. This module
integrates Eq. `ode2` for any φ̇(θ), ψ̇(θ) and gives the closed forms:

* constant bending, Eq. `sol`;
* constant bending and torsion, via the s-frame of Eq. `s`;
* oscillating bending and torsion φ̇ = ω cos αθ, ψ̇ = ω sin αθ, Eqs. `r`,
  `vectors`, whose centre line is periodic (Eq. `constraint`) for
  α = −(1+ω²)/2 (Eq. `a_value`), with L/λ = √g0 = 1 + 1/ω² (Eq. `metric_solution`).

Conventions. Arclength along the centre line is R dθ in both of the paper's
conventions: the "stretched" one of Eq. `linear_metric` (√g0 x = Rθ) and the
numerical one of Sec. VIII (dx = R dθ, √g_xx = 1 − y/R, ends at distance
λ = L/√g0, Eq. `constraint2`). Every formula here in terms of R therefore holds
in both; only Eq. `wavelength`'s metric-slope form depends on the convention
(see :func:`wavelength_from_metric_slope`).

The oscillating solution is written with the finite products θ0′ω′ = 2ω/(1+ω²)
and θ0′²ω′ = 2ω(1−ω²)/(1+ω²)², so ω = 1 (√g0 = 2, θ0′ = 0, ω′ = ∞) is regular.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .errors import InputError
from .shape import Frame, frame_positions

Rate = Callable[[float], float]


@dataclass(frozen=True)
class FrameSolution:
    """Frame r̂1, r̂2, r̂3 = r̂1×r̂2 and centre line l at angles θ_m.

    Attributes
    ----------
    theta_m : numpy.ndarray
        (M,) angles θ.
    r1_m3, r2_m3, r3_m3 : numpy.ndarray
        (M, 3) frame vectors.
    l_m3 : numpy.ndarray
        (M, 3) centre line, l(0) = 0.
    """

    theta_m: np.ndarray
    r1_m3: np.ndarray
    r2_m3: np.ndarray
    r3_m3: np.ndarray
    l_m3: np.ndarray


# --------------------------------------------------------------------------- Eq. ode2


def frame_rhs(theta: float, state_9: np.ndarray, phidot: Rate, psidot: Rate,
              R: float = 1.0) -> np.ndarray:
    """d/dθ of (r̂1, r̂2, l): Eq. `ode2` with r̂3 = r̂1×r̂2, and dl/dθ = R r̂1.

    Parameters
    ----------
    theta : float
        The angle θ.
    state_9 : numpy.ndarray
        (r̂1, r̂2, l), nine values.
    phidot, psidot : callable
        θ ↦ the bending rate φ̇ and the twisting rate ψ̇.
    R : float
        Material length per radian.

    Returns
    -------
    numpy.ndarray
        The nine derivatives.
    """
    r1, r2 = state_9[0:3], state_9[3:6]
    r3 = np.cross(r1, r2)
    return np.concatenate([phidot(theta) * r3 + r2, psidot(theta) * r3 - r1, R * r1])


def integrate_frame(phidot: Rate, psidot: Rate, theta: np.ndarray,
                    r1_0=(1.0, 0.0, 0.0), r2_0=(0.0, 1.0, 0.0), R: float = 1.0,
                    rtol: float = 1e-12, atol: float = 1e-12) -> FrameSolution:
    """Integrate Eq. `ode2` (DOP853) from r̂1(0) = r1_0, r̂2(0) = r2_0, l(0) = 0.

    ``theta`` is a sorted grid of angles, which may extend to either side of 0.

    Parameters
    ----------
    phidot, psidot : callable
        θ ↦ the bending and twisting rates.
    theta : numpy.ndarray
        Sorted 1-D angles.
    r1_0, r2_0 : sequence of float
        The orthonormal frame at θ = 0.
    R : float
        Material length per radian.
    rtol, atol : float
        The integrator's tolerances.

    Returns
    -------
    FrameSolution
        The frame and centre line at ``theta``.

    Raises
    ------
    InputError
        For a grid that is not sorted and 1-D, or a frame that is not orthonormal.
    """
    theta_m = np.asarray(theta, dtype=float)
    if theta_m.ndim != 1:
        raise InputError(f"theta must be a sorted 1-D array of angles, got shape {theta_m.shape}")
    drops = np.flatnonzero(np.diff(theta_m) < 0)
    if drops.size:
        k = int(drops[0])
        raise InputError(f"theta must be sorted (non-decreasing), but theta[{k + 1}] = "
                         f"{theta_m[k + 1]:g} < theta[{k}] = {theta_m[k]:g}")
    r1_0, r2_0 = np.asarray(r1_0, dtype=float), np.asarray(r2_0, dtype=float)
    gram_22 = np.array([[r1_0 @ r1_0, r1_0 @ r2_0], [r1_0 @ r2_0, r2_0 @ r2_0]])
    if not np.allclose(gram_22, np.eye(2), atol=1e-12):
        raise InputError(f"r1_0 = {r1_0} and r2_0 = {r2_0} must be orthonormal")
    y0 = np.concatenate([r1_0, r2_0, np.zeros(3)])
    state_m9 = np.tile(y0, (len(theta_m), 1))
    for side_k in (np.flatnonzero(theta_m < 0)[::-1], np.flatnonzero(theta_m > 0)):
        if len(side_k) == 0:
            continue
        sol = solve_ivp(frame_rhs, (0.0, theta_m[side_k[-1]]), y0, method="DOP853",
                        t_eval=theta_m[side_k], args=(phidot, psidot, R), rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"integration of Eq. ode2 failed: {sol.message}")
        state_m9[side_k] = sol.y.T
    r1_m3, r2_m3, l_m3 = state_m9[:, 0:3], state_m9[:, 3:6], state_m9[:, 6:9]
    return FrameSolution(theta_m, r1_m3, r2_m3, np.cross(r1_m3, r2_m3), l_m3)


# --------------------------------------------------------------------------- Eq. sol


def _bending_frame(theta_m: np.ndarray, a: float, w: float):
    """Solution of ds1/dθ = a s2 + w s1×s2, ds2/dθ = −a s1 from s1 = x̂, s2 = ŷ.

    Eq. `sol` for a = 1 (and Eqs. `ode3`, `ode4`, `solb` for the s-frame), with
    1/θ0 = κ = √(a² + w²), θ0 = a/κ, θ0ω = w/κ, θ0²ω = aw/κ²: regular at a = 0.
    Returns s1, s2, s3 and ∫0^θ s1, ∫0^θ s2, all of shape (M, 3).
    """
    kappa = np.hypot(a, w)
    t0, t0w, t00w = a / kappa, w / kappa, a * w / kappa**2
    sin, one_cos = np.sin(kappa * theta_m), 1.0 - np.cos(kappa * theta_m)
    s1 = np.stack([1.0 - one_cos, t0 * sin, t0w * sin], axis=-1)
    s2 = np.stack([-t0 * sin, 1.0 - t0**2 * one_cos, -t00w * one_cos], axis=-1)
    s3 = np.stack([-t0w * sin, -t00w * one_cos, 1.0 - (1.0 - t0**2) * one_cos], axis=-1)
    arc = theta_m - sin / kappa  # ∫ (1 − cos κθ)
    int_s1 = np.stack([sin / kappa, t0 * one_cos / kappa, t0w * one_cos / kappa], axis=-1)
    int_s2 = np.stack([-t0 * one_cos / kappa, theta_m - t0**2 * arc, -t00w * arc], axis=-1)
    return s1, s2, s3, int_s1, int_s2


def constant_bending(theta: np.ndarray, omega: float, R: float = 1.0) -> FrameSolution:
    """Eq. `sol` and its centre line: constant bending φ̇ = ω, ψ̇ = 0, r̂1(0) = x̂, r̂2(0) = ŷ.

    Parameters
    ----------
    theta : numpy.ndarray
        Angles θ.
    omega : float
        The bending rate ω.
    R : float
        Material length per radian.

    Returns
    -------
    FrameSolution
        The frame and centre line at ``theta``.
    """
    theta_m = np.asarray(theta, dtype=float)
    r1, r2, r3, int_r1, _ = _bending_frame(theta_m, 1.0, omega)
    return FrameSolution(theta_m, r1, r2, r3, R * int_r1)


def constant_bending_torsion(theta: np.ndarray, phidot: float, psidot: float,
                             R: float = 1.0) -> FrameSolution:
    """Constant φ̇, ψ̇ (Sec. VII) from r̂1(0) = x̂, r̂2(0) = ŷ.

    The s-frame of Eq. `s` obeys Eq. `ode3`, i.e. Eq. `sol` with ω = √(φ̇²+ψ̇²)
    in axes x̂′ = ŝ1(0), ŷ′ = ŝ2(0), ẑ′ = ŝ3 = r̂3(0) = ẑ; inverting Eq. `s`,
    r̂1 = (φ̇ ŝ1 − ψ̇ ŝ2)/ω, r̂2 = (ψ̇ ŝ1 + φ̇ ŝ2)/ω, r̂3 = ŝ3.

    Parameters
    ----------
    theta : numpy.ndarray
        Angles θ.
    phidot, psidot : float
        The constant bending and twisting rates.
    R : float
        Material length per radian.

    Returns
    -------
    FrameSolution
        The frame and centre line at ``theta``.
    """
    w = float(np.hypot(phidot, psidot))
    if w == 0.0:
        return constant_bending(theta, 0.0, R)
    theta_m = np.asarray(theta, dtype=float)
    c, s = phidot / w, psidot / w
    axes_33 = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # columns x̂′, ŷ′, ẑ′
    s1, s2, s3, int_s1, int_s2 = (v @ axes_33.T for v in _bending_frame(theta_m, 1.0, w))
    return FrameSolution(theta_m, c * s1 - s * s2, s * s1 + c * s2, s3,
                         R * (c * int_s1 - s * int_s2))


# --------------------------------------------------------------------------- Eqs. r, vectors


def oscillating_vectors_any_alpha(theta: np.ndarray, omega: float, alpha: float):
    """r̂1, r̂2, r̂3 for φ̇ = ω cos αθ, ψ̇ = ω sin αθ and any α (Eqs. `ode4`, `solb`, `r`).

    The s-frame follows Eq. `solb` (Eq. `sol` in θ′ = (1+α)θ, ω′ = ω/(1+α));
    inverting Eq. `s`, r̂1 = cos αθ ŝ1 − sin αθ ŝ2 (which is Eq. `r`),
    r̂2 = sin αθ ŝ1 + cos αθ ŝ2, r̂3 = ŝ3. The centre line is periodic only
    for α = :func:`alpha` (ω); see :func:`oscillating_solution`.

    Parameters
    ----------
    theta : numpy.ndarray
        (M,) angles θ.
    omega, alpha : float
        The amplitude ω and the frequency α of the rates.

    Returns
    -------
    r1_m3, r2_m3, r3_m3 : numpy.ndarray
        (M, 3) frame vectors.

    Raises
    ------
    InputError
        For ω = 0 with α = −1.
    """
    if 1.0 + alpha == 0.0 and omega == 0.0:
        raise InputError("omega = 0 with alpha = -1 is the trivial circle; use constant_bending, "
                         "or give omega ≠ 0 or alpha ≠ -1")
    theta_m = np.asarray(theta, dtype=float)
    s1, s2, s3, _, _ = _bending_frame(theta_m, 1.0 + alpha, omega)
    c, s = np.cos(alpha * theta_m)[:, None], np.sin(alpha * theta_m)[:, None]
    return c * s1 - s * s2, s * s1 + c * s2, s3


def _oscillating_constants(omega: float):
    """α, θ0′, θ0′ω′, θ0′²ω′ for Eq. `vectors` (Eqs. `pdefs`, `a_value`)."""
    w2 = omega * omega
    t = (1.0 - w2) / (1.0 + w2)
    p = 2.0 * omega / (1.0 + w2)
    return alpha(omega), t, p, t * p


def oscillating_solution(theta: np.ndarray, omega: float, R: float = 1.0) -> FrameSolution:
    """Eq. `vectors` (all nine components, as printed) and its closed-form centre line.

    φ̇ = ω cos αθ, ψ̇ = ω sin αθ with α = −(1+ω²)/2, r̂1(0) = x̂, r̂2(0) = ŷ.
    Integrating r̂1 with c = cos αθ, s = sin αθ, t = θ0′:
    l^x/R = (1−t)θ/2 + (1+t) sin 2αθ/(4α),
    l^y/R = −(1−t²)(1−c)/α − t(1+t)s²/(2α),
    l^z/R = θ0′²ω′(1−c)/α − (θ0′²ω′ + θ0′ω′)s²/(2α).

    Parameters
    ----------
    theta : numpy.ndarray
        Angles θ.
    omega : float
        ω of Eq. `metric_solution`, finite.
    R : float
        Material length per radian.

    Returns
    -------
    FrameSolution
        The frame and centre line at ``theta``.

    Examples
    --------
    After one wave, Θ = 2π/|α|, the centre line has advanced by λ/R along x
    (Eq. `constraint`) and come back in y and z:

    >>> w = omega(4 / 3)
    >>> sol = oscillating_solution(np.array([theta_period(4 / 3)]), w)
    >>> print(np.round(sol.l_m3[0], 6) + 0.0)
    [2.356194 0.       0.      ]
    >>> print(wavelength(4 / 3, 1.0))
    2.356194
    """
    if not np.isfinite(omega):
        raise InputError(f"omega must be finite, got {omega!r}")
    theta_m = np.asarray(theta, dtype=float)
    a, t, p, q = _oscillating_constants(omega)
    c, s = np.cos(a * theta_m), np.sin(a * theta_m)
    r1 = np.stack([c**2 - s**2 * t,
                   (1 - c) * s * t**2 - c * s * t - s,
                   (1 - c) * s * q - c * s * p], axis=-1)
    r2 = np.stack([c * s * t + c * s,
                   (c**2 - c) * t**2 - s**2 * t + c,
                   (c**2 - c) * q - s**2 * p], axis=-1)
    r3 = np.stack([s * p, (c - 1) * q, -c * t**2 + c + t**2], axis=-1)
    l = np.stack([(1 - t) * theta_m / 2 + (1 + t) * np.sin(2 * a * theta_m) / (4 * a),
                  -(1 - t**2) * (1 - c) / a - t * (1 + t) * s**2 / (2 * a),
                  q * (1 - c) / a - (q + p) * s**2 / (2 * a)], axis=-1)
    return FrameSolution(theta_m, r1, r2, r3, R * l)


# --------------------------------------------------------------------------- √g0, ω, λ


def _check_sqrt_g0(sqrt_g0: float) -> float:
    if not sqrt_g0 > 1.0 or not np.isfinite(sqrt_g0):
        raise InputError(f"sqrt_g0 = {sqrt_g0!r} is invalid: the analytic solution needs a "
                         "finite sqrt_g0 > 1 (edge longer than its end-to-end distance)")
    return float(sqrt_g0)


def _check_positive(name: str, value: float) -> float:
    if not value > 0.0 or not np.isfinite(value):
        raise InputError(f"{name} = {value!r} is invalid: it must be finite and positive")
    return float(value)


def omega(sqrt_g0: float) -> float:
    """ω = 1/√(√g0 − 1), Eq. `metric_solution`.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 = L/λ > 1, the edge's length over its end-to-end distance.

    Returns
    -------
    float
        ω.

    Raises
    ------
    InputError
        For √g0 ≤ 1 or not finite.

    Examples
    --------
    >>> print(omega(4 / 3))          # the strip of Fig. `strip_comparison`
    1.7320508
    """
    return 1.0 / np.sqrt(_check_sqrt_g0(sqrt_g0) - 1.0)


def alpha(omega: float) -> float:
    """α = −(1 + ω²)/2, Eq. `a_value`.

    Parameters
    ----------
    omega : float
        ω of Eq. `metric_solution`.

    Returns
    -------
    float
        α, the rate at which bending turns into twisting along θ.
    """
    return -(1.0 + omega * omega) / 2.0


def sqrt_g0_from_omega(omega: float) -> float:
    """√g0 = 1 + 1/ω², Eq. `metric_solution` (the inverse of :func:`omega`).

    Parameters
    ----------
    omega : float
        ω ≠ 0.

    Returns
    -------
    float
        √g0.

    Raises
    ------
    InputError
        For ω = 0 or not finite.
    """
    return 1.0 + 1.0 / _check_positive("omega", abs(omega)) ** 2


def theta_period(sqrt_g0: float) -> float:
    """Angle Θ = 2π/|α| of one wave of Eq. `vectors`.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.

    Returns
    -------
    float
        Θ, radians.

    Examples
    --------
    >>> print(theta_period(4 / 3))   # α = −2 at √g0 = 4/3
    3.14159265
    """
    return 2.0 * np.pi / abs(alpha(omega(sqrt_g0)))


def wavelength(sqrt_g0: float, R: float) -> float:
    """λ = l^x(Θ) = 4πRω²/(1+ω²)² (the equation after Eq. `vectors`).

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    R : float
        Material length per radian, > 0.

    Returns
    -------
    float
        The wavelength λ, in the units of R.

    Examples
    --------
    >>> import math
    >>> print(wavelength(4 / 3, R=200 / math.pi))   # L = 200: λ = L/√g0
    150.0
    """
    w2 = omega(sqrt_g0) ** 2
    return 4.0 * np.pi * _check_positive("R", R) * w2 / (1.0 + w2) ** 2


def strip_length(sqrt_g0: float, R: float) -> float:
    """Material (arc) length of one wave, L = RΘ = √g0 λ.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    R : float
        Material length per radian, > 0.

    Returns
    -------
    float
        L.
    """
    return _check_positive("R", R) * theta_period(sqrt_g0)


def radius_for_wavelength(sqrt_g0: float, lam: float) -> float:
    """The R for which one wave of Eq. `vectors` has length ``lam``.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    lam : float
        The wavelength λ, > 0.

    Returns
    -------
    float
        R = λ/:func:`wavelength` (√g0, 1).
    """
    return _check_positive("lam", lam) / wavelength(sqrt_g0, 1.0)


def wavelength_from_metric_slope(sqrt_g0: float, dgxx_dy: float) -> float:
    """λ from the last form of Eq. `wavelength`: 2π/λ = |∂g_xx/∂y|_{y=0} / (4(√g0 − 1)).

    This form assumes the stretched metric of Eq. `linear_metric`,
    √g_xx = √g0(1 − y/R), whose slope −2g0/R reproduces 2π/λ = g0/(2R(√g0 − 1))
    and :func:`wavelength`. In the numerical convention (√g_xx = 1 − y/R,
    slope −2/R) it gives a λ too long by a factor g0; use :func:`wavelength`.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    dgxx_dy : float
        ∂g_xx/∂y at the edge, ≠ 0 (its sign is ignored).

    Returns
    -------
    float
        λ.
    """
    _check_sqrt_g0(sqrt_g0)
    return 8.0 * np.pi * (sqrt_g0 - 1.0) / _check_positive("|dgxx_dy|", abs(dgxx_dy))


# --------------------------------------------------------------------------- Fig. edge


def edge_curve(sqrt_g0: float, lam: float = 1.0, n: int = 1000, periods: float = 3.0):
    """(l^x, l^y) of Eq. `vectors`' centre line over ``periods`` waves (Fig. `edge`).

    R = :func:`radius_for_wavelength` (√g0, lam), so every √g0 has wavelength ``lam``.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    lam : float
        The wavelength.
    n : int
        Points.
    periods : float
        Waves, > 0.

    Returns
    -------
    lx_n, ly_n : numpy.ndarray
        (n,) the centre line's x and y.
    """
    R = radius_for_wavelength(sqrt_g0, lam)
    theta_n = np.linspace(0.0, _check_positive("periods", periods) * theta_period(sqrt_g0), n)
    l_n3 = oscillating_solution(theta_n, omega(sqrt_g0), R).l_m3
    return l_n3[:, 0], l_n3[:, 1]


def self_contact_gap(sqrt_g0: float) -> float:
    """Signed gap, in units of λ, between the two flanks of one wave of the centre line.

    By symmetry l^{y,z}(Θ−θ) = l^{y,z}(θ) and l^x(Θ−θ) = λ − l^x(θ): points θ and
    Θ−θ of the rising and falling flank differ only in x, by λ − 2l^x(θ), across
    the crest axis x = λ/2. The gap is the smallest of these over the rising
    flank 0 ≤ θ ≤ Θ/4: positive while the curve is embedded, zero when it first
    touches itself in 3-D (and in the projection of Fig. `edge`, since l^y
    agrees too), negative once it passes through itself. l^x is largest where
    r̂1^x = cos² αθ − θ0′ sin² αθ = 0, or at θ = Θ/4 if θ0′ ≤ 0 (√g0 ≤ 2).

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.

    Returns
    -------
    float
        The gap over λ: > 0 embedded, 0 touching, < 0 through itself.
    """
    w = omega(sqrt_g0)
    a, t, _, _ = _oscillating_constants(w)
    theta_max = np.arctan(1.0 / np.sqrt(t)) / abs(a) if t > 0 else np.pi / (2 * abs(a))
    lx_max = oscillating_solution(np.array([theta_max]), w).l_m3[0, 0]
    return 1.0 - 2.0 * lx_max / wavelength(sqrt_g0, 1.0)


def self_contact_sqrt_g0(xtol: float = 1e-13) -> float:
    """√g0 ≈ 5.6033 above which the centre line of Eq. `vectors` intersects itself.

    Root of :func:`self_contact_gap`. The flanks meet at the crest (and, at the
    same time, the trough) axis of the wave, the paper's "center of the wave";
    equivalently √g0 = 1 + sec β with tan β − β = π. The paper's "≈ 5.61" was
    read off drawings. The projected curve (l^x, l^y) crosses itself earlier,
    from √g0 = 3 + √5 ≈ 5.236, where r̂1 = ±ẑ and a small loop is born on each
    flank; that is an artefact of projection, not a contact.

    Parameters
    ----------
    xtol : float
        Absolute tolerance of the root.

    Returns
    -------
    float
        √g0 of first self-contact.

    Examples
    --------
    >>> print(self_contact_sqrt_g0())
    5.6033
    """
    return brentq(self_contact_gap, 2.0, 20.0, xtol=xtol, rtol=4 * np.finfo(float).eps)


# --------------------------------------------------------------------------- strips


def oscillating_frame(sqrt_g0: float, R: float) -> Frame:
    """frame(θ_m) -> (l_m3, r̂2_m3, r̂3_m3) of Eq. `vectors` for :func:`frame_positions`.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    R : float
        Material length per radian, > 0.

    Returns
    -------
    callable
        θ_m ↦ the centre line and the frame vectors r̂2, r̂3, each (M, 3).
    """
    w, R = omega(sqrt_g0), _check_positive("R", R)

    def frame(theta_m: np.ndarray):
        sol = oscillating_solution(theta_m, w, R)
        return sol.l_m3, sol.r2_m3, sol.r3_m3

    return frame


def strip_positions(material_i3: np.ndarray, sqrt_g0: float, R: float) -> np.ndarray:
    """Positions u = l(θ) + r̂2 y + r̂3 z (Eq. `uform2`, q = 0) of Eq. `vectors`, θ = x/R.

    Periodic: u(x + L) = u(x) + λ x̂ with L = :func:`strip_length`, λ = :func:`wavelength`.

    Parameters
    ----------
    material_i3 : numpy.ndarray
        (N, 3) material positions, y and z measured from the centre line.
    sqrt_g0 : float
        √g0 > 1.
    R : float
        Material length per radian, > 0.

    Returns
    -------
    numpy.ndarray
        (N, 3) positions.
    """
    return frame_positions(material_i3, R, oscillating_frame(sqrt_g0, R),
                           theta_period=theta_period(sqrt_g0),
                           wavelength=wavelength(sqrt_g0, R))
