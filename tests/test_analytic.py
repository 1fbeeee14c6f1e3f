"""Closed forms of Secs. V–VII against direct integration of Eq. `ode2`."""

import numpy as np
import pytest
from scipy.optimize import brentq

from aseleaf import analytic as an
from aseleaf.errors import InputError

TOL = 1e-9
OMEGAS = [0.3, 0.7, 1.0, 1.5, np.sqrt(3.0), 3.0]  # both sides of ω = 1 (√g0 = 2)
SQRT_G0S = [1.2, 4.0 / 3.0, 2.0, 3.0, 5.0]


def oscillating_rates(w, a):
    return (lambda th: w * np.cos(a * th)), (lambda th: w * np.sin(a * th))


def assert_same_frame(sol, ref, tol=TOL, with_l=True):
    for name in ("r1_m3", "r2_m3", "r3_m3") + (("l_m3",) if with_l else ()):
        np.testing.assert_allclose(getattr(sol, name), getattr(ref, name), rtol=0, atol=tol,
                                   err_msg=name)


def cross2(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def segment_crossings(p_n2):
    """Number of crossings of non-adjacent segments of the polyline p_n2."""
    a_s2, d_s2 = p_n2[:-1], np.diff(p_n2, axis=0)
    f_ss2 = a_s2[None, :, :] - a_s2[:, None, :]
    cross = cross2(d_s2[:, None, :], d_s2[None, :, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = cross2(f_ss2, d_s2[None, :, :]) / cross
        u = cross2(f_ss2, d_s2[:, None, :]) / cross
    i, j = np.indices(cross.shape)
    hit = (s >= 0) & (s <= 1) & (u >= 0) & (u <= 1) & (j > i + 1)
    return int(hit.sum())


# --------------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("w", OMEGAS)
def test_vectors_match_integration(w):
    a, R = an.alpha(w), 1.7
    theta_m = np.linspace(-1.0, 2.5 * an.theta_period(an.sqrt_g0_from_omega(w)), 150)
    ref = an.integrate_frame(*oscillating_rates(w, a), theta_m, R=R)
    assert_same_frame(an.oscillating_solution(theta_m, w, R), ref, tol=TOL * R)


@pytest.mark.parametrize("w", OMEGAS)
def test_any_alpha_reduces_to_vectors(w):
    theta_m = np.linspace(0.0, 10.0, 50)
    sol = an.oscillating_solution(theta_m, w)
    for v_m3, ref_m3 in zip(an.oscillating_vectors_any_alpha(theta_m, w, an.alpha(w)),
                            (sol.r1_m3, sol.r2_m3, sol.r3_m3), strict=True):
        np.testing.assert_allclose(v_m3, ref_m3, rtol=0, atol=1e-13)


@pytest.mark.parametrize("a", [-0.8, -1.0, -1.3, 0.5])
def test_any_alpha_matches_integration(a):
    w, theta_m = 0.8, np.linspace(0.0, 15.0, 100)
    ref = an.integrate_frame(*oscillating_rates(w, a), theta_m)
    r1, r2, r3 = an.oscillating_vectors_any_alpha(theta_m, w, a)
    for v_m3, ref_m3 in zip((r1, r2, r3), (ref.r1_m3, ref.r2_m3, ref.r3_m3), strict=True):
        np.testing.assert_allclose(v_m3, ref_m3, rtol=0, atol=TOL)


@pytest.mark.parametrize("w", [0.0, 0.5, 2.0])
def test_constant_bending_matches_integration(w):
    theta_m = np.linspace(0.0, 20.0, 100)
    ref = an.integrate_frame(lambda th: w, lambda th: 0.0, theta_m, R=1.3)
    assert_same_frame(an.constant_bending(theta_m, w, R=1.3), ref)


@pytest.mark.parametrize("w", [0.5, 2.0])
def test_constant_bending_as_printed(w):
    """Eq. `sol` and its l(θ), transcribed from the paper."""
    th, R = np.linspace(0.0, 9.0, 40), 1.3
    t0 = 1.0 / np.sqrt(1.0 + w**2)
    c, s = np.cos(th / t0), np.sin(th / t0)
    r1 = np.stack([c, t0 * s, t0 * w * s], axis=-1)
    r2 = np.stack([-t0 * s, 1 - t0**2 * (1 - c), -w * t0**2 * (1 - c)], axis=-1)
    r3 = np.stack([-t0 * w * s, -t0**2 * w * (1 - c), t0**2 + (1 - t0**2) * c], axis=-1)
    l = R * np.stack([s * t0, (1 - c) * t0**2, w * (1 - c) * t0**2], axis=-1)
    sol = an.constant_bending(th, w, R)
    got = (sol.r1_m3, sol.r2_m3, sol.r3_m3, sol.l_m3)
    for v_m3, ref_m3 in zip(got, (r1, r2, r3, l), strict=True):
        np.testing.assert_allclose(v_m3, ref_m3, rtol=0, atol=1e-13)


@pytest.mark.parametrize("w", [0.5, 2.0])
def test_Bcond2_needs_the_factor_iw_over_theta0(w):
    """docs/paper_notes.md, "Bcond2: a factor of 2": B(θ0⁻² − 1) = −(iω/θ0) B×A, not iω/2θ0.

    A and B are read off Eq. `sol` (r̂2 = A + Re[B e^(iθ/θ0)], Eq. `solform`).
    """
    t0 = 1.0 / np.sqrt(1.0 + w**2)
    A = np.array([0.0, 1.0 - t0**2, -w * t0**2])
    B = np.array([1j * t0, t0**2, w * t0**2])
    th = np.linspace(0.0, 9.0, 40)
    r2_m3 = A + (B[None, :] * np.exp(1j * th / t0)[:, None]).real
    np.testing.assert_allclose(r2_m3, an.constant_bending(th, w).r2_m3, atol=1e-13)
    assert abs(B @ B) < 1e-14 and (B @ B.conj()).real == pytest.approx(2 * t0**2)  # Eq. Bcond
    np.testing.assert_allclose(A, 1j * w / (2 * t0) * np.cross(B, B.conj()), atol=1e-14)
    lhs = B * (t0**-2 - 1.0)
    np.testing.assert_allclose(lhs, -1j * w / t0 * np.cross(B, A), atol=1e-14)
    assert np.abs(lhs + 1j * w / (2 * t0) * np.cross(B, A)).max() > 0.1  # as printed


@pytest.mark.parametrize("phidot, psidot", [(0.7, 0.0), (0.7, -1.3), (0.0, 2.0), (-1.1, 0.4)])
def test_constant_bending_torsion_matches_integration(phidot, psidot):
    theta_m = np.linspace(0.0, 20.0, 100)
    ref = an.integrate_frame(lambda th: phidot, lambda th: psidot, theta_m, R=0.9)
    assert_same_frame(an.constant_bending_torsion(theta_m, phidot, psidot, R=0.9), ref)


@pytest.mark.parametrize("make", [
    lambda th: an.oscillating_solution(th, 0.4),
    lambda th: an.oscillating_solution(th, 1.0),
    lambda th: an.oscillating_solution(th, 2.5),
    lambda th: an.constant_bending_torsion(th, 0.3, 1.2),
    lambda th: an.integrate_frame(lambda t: np.sin(t), lambda t: 1.0 + t**2 / 50, th),
])
def test_frame_orthonormal_right_handed(make):
    sol = make(np.linspace(0.0, 12.0, 80))
    r_m33 = np.stack([sol.r1_m3, sol.r2_m3, sol.r3_m3], axis=1)
    gram_m33 = r_m33 @ r_m33.transpose(0, 2, 1)
    np.testing.assert_allclose(gram_m33, np.broadcast_to(np.eye(3), gram_m33.shape), atol=TOL)
    np.testing.assert_allclose(np.linalg.det(r_m33), 1.0, atol=TOL)


# --------------------------------------------------------------------------- λ and √g0


@pytest.mark.parametrize("sqrt_g0", SQRT_G0S)
def test_period_of_integrated_centre_line(sqrt_g0):
    """l^x(Θ) = λ, RΘ/λ = √g0, l^y, l^z and the frame periodic (Eqs. `constraint`)."""
    R, w = 2.3, an.omega(sqrt_g0)
    Theta, lam = an.theta_period(sqrt_g0), an.wavelength(sqrt_g0, R)
    theta_m = np.linspace(0.0, 2 * Theta, 41)  # Θ at index 20
    sol = an.integrate_frame(*oscillating_rates(w, an.alpha(w)), theta_m, R=R)
    shift_m3 = sol.l_m3[20:] - sol.l_m3[:21]
    np.testing.assert_allclose(shift_m3, np.tile([lam, 0, 0], (21, 1)), atol=TOL * R)
    np.testing.assert_allclose(R * Theta / sol.l_m3[20, 0], sqrt_g0, rtol=TOL)
    np.testing.assert_allclose(an.strip_length(sqrt_g0, R) / lam, sqrt_g0, rtol=1e-14)
    for name in ("r1_m3", "r2_m3", "r3_m3"):
        v_m3 = getattr(sol, name)
        np.testing.assert_allclose(v_m3[20:], v_m3[:21], atol=TOL)


@pytest.mark.parametrize("sqrt_g0", SQRT_G0S)
def test_wavelength_formulas(sqrt_g0):
    """Eq. `wavelength`: its R form holds; its metric-slope form is the stretched convention."""
    R, g0 = 3.1, sqrt_g0**2
    lam = an.wavelength(sqrt_g0, R)
    np.testing.assert_allclose(2 * np.pi / lam, g0 / (2 * R * (sqrt_g0 - 1)), rtol=1e-14)
    w = an.omega(sqrt_g0)
    a, t0p = an.alpha(w), (1 - w**2) / (1 + w**2)
    np.testing.assert_allclose(2 * np.pi / abs(a) * R * (1 - t0p) / 2, lam, rtol=1e-14)
    stretched = an.wavelength_from_metric_slope(sqrt_g0, -2 * g0 / R)  # √g_xx = √g0(1 − y/R)
    numerical = an.wavelength_from_metric_slope(sqrt_g0, -2 / R)  # √g_xx = 1 − y/R
    np.testing.assert_allclose(stretched, lam, rtol=1e-14)
    np.testing.assert_allclose(numerical, g0 * lam, rtol=1e-14)
    np.testing.assert_allclose(an.radius_for_wavelength(sqrt_g0, lam), R, rtol=1e-14)
    np.testing.assert_allclose(an.sqrt_g0_from_omega(w), sqrt_g0, rtol=1e-14)


def test_strip_comparison_numbers():
    """Fig. `strip_comparison`: L = 200, R = 200/π, √g0 = 4/3."""
    sqrt_g0, R = 4.0 / 3.0, 200.0 / np.pi
    w = an.omega(sqrt_g0)
    assert w**2 == pytest.approx(3.0, rel=1e-14)
    assert an.alpha(w) == pytest.approx(-2.0, rel=1e-14)
    assert an.theta_period(sqrt_g0) == pytest.approx(np.pi, rel=1e-14)
    assert an.wavelength(sqrt_g0, R) == pytest.approx(150.0, rel=1e-14)
    assert an.strip_length(sqrt_g0, R) == pytest.approx(200.0, rel=1e-14)
    assert an.radius_for_wavelength(sqrt_g0, 150.0) == pytest.approx(R, rel=1e-14)


# --------------------------------------------------------------------------- Fig. edge


@pytest.mark.parametrize("sqrt_g0", [1.5, 2.0, 4.0])
def test_edge_curve_fixed_wavelength(sqrt_g0):
    lx_n, ly_n = an.edge_curve(sqrt_g0, lam=2.0, n=301, periods=3)
    assert lx_n.shape == ly_n.shape == (301,)
    assert lx_n[-1] == pytest.approx(6.0, rel=1e-12)
    np.testing.assert_allclose(ly_n[[0, 100, 200, 300]], 0.0, atol=1e-12)  # troughs
    assert ly_n.min() >= -1e-12


def test_self_contact():
    """The paper's ≈ 5.61 is read off drawings; the converged value is 5.60334."""
    sqrt_g0 = an.self_contact_sqrt_g0()
    assert sqrt_g0 == pytest.approx(5.61, abs=0.01)
    beta = brentq(lambda b: np.tan(b) - b - np.pi, 0.5, np.pi / 2 - 1e-9, xtol=1e-15)
    assert sqrt_g0 == pytest.approx(1 + 1 / np.cos(beta), abs=1e-10)
    assert an.self_contact_gap(sqrt_g0 - 0.01) > 0 > an.self_contact_gap(sqrt_g0 + 0.01)
    assert an.self_contact_gap(1.5) == pytest.approx(0.5)  # l^x monotone for √g0 ≤ 2


def test_self_contact_is_a_3d_contact_of_integrated_centre_line():
    """At the root, points θ* and Θ − θ* of the integrated centre line coincide in 3-D."""
    sqrt_g0, R = an.self_contact_sqrt_g0(), 1.0
    w, Theta = an.omega(sqrt_g0), an.theta_period(sqrt_g0)
    rates = oscillating_rates(w, an.alpha(w))
    theta_m = np.linspace(0.0, Theta / 4, 2001)
    lx_m = an.integrate_frame(*rates, theta_m, R=R).l_m3[:, 0]
    theta_star = theta_m[np.argmax(lx_m)]
    l_23 = an.integrate_frame(*rates, [theta_star, Theta - theta_star], R=R).l_m3
    assert np.linalg.norm(l_23[0] - l_23[1]) < 1e-6 * an.wavelength(sqrt_g0, R)
    below = an.integrate_frame(*oscillating_rates(an.omega(5.5), an.alpha(an.omega(5.5))),
                               [theta_star, Theta - theta_star]).l_m3
    assert np.linalg.norm(below[0] - below[1]) > 1e-3


def test_projection_loops_before_contact():
    """(l^x, l^y) loops from √g0 = 3 + √5, where r̂1 = ±ẑ: a projection artefact."""
    for sqrt_g0, crossings in [(5.1, 0), (5.2, 0), (5.3, 4), (5.5, 4)]:
        lx_n, ly_n = an.edge_curve(sqrt_g0, n=1201, periods=2)
        assert segment_crossings(np.stack([lx_n, ly_n], axis=-1)) == crossings
    sqrt_g0 = 3 + np.sqrt(5)
    theta_m = np.linspace(0, an.theta_period(sqrt_g0) / 2, 20001)
    r1_m3 = an.oscillating_solution(theta_m, an.omega(sqrt_g0)).r1_m3
    assert np.abs(r1_m3[:, 2]).max() == pytest.approx(1.0, abs=1e-8)


# --------------------------------------------------------------------------- strips


@pytest.mark.parametrize("sqrt_g0", [4.0 / 3.0, 2.0, 3.5])
def test_strip_positions_periodic(sqrt_g0):
    R = 200 / np.pi
    L, lam = an.strip_length(sqrt_g0, R), an.wavelength(sqrt_g0, R)
    rng = np.random.default_rng(0)
    X_i3 = rng.uniform([-L, -5.0, -1.0], [L, 5.0, 1.0], size=(50, 3))
    u_i3 = an.strip_positions(X_i3, sqrt_g0, R)
    for k in (1, 2):
        shifted_i3 = an.strip_positions(X_i3 + [k * L, 0, 0], sqrt_g0, R)
        np.testing.assert_allclose(shifted_i3 - u_i3, np.tile([k * lam, 0, 0], (50, 1)),
                                   atol=1e-9 * R)


def test_strip_positions_follow_frame():
    """u = l + r̂2 y + r̂3 z at θ = x/R, with l, r̂2, r̂3 from integrating Eq. `ode2`."""
    sqrt_g0, R = 4.0 / 3.0, 200 / np.pi
    w = an.omega(sqrt_g0)
    X_i3 = np.array([[0.0, 0, 0], [30.0, 2, 0], [150.0, -3, 0.5], [260.0, 1, -0.4]])
    ref = an.integrate_frame(*oscillating_rates(w, an.alpha(w)), X_i3[:, 0] / R, R=R)
    ref_i3 = ref.l_m3 + ref.r2_m3 * X_i3[:, 1:2] + ref.r3_m3 * X_i3[:, 2:3]
    np.testing.assert_allclose(an.strip_positions(X_i3, sqrt_g0, R), ref_i3, atol=1e-8 * R)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("call, value", [
    (lambda: an.omega(1.0), "1.0"),
    (lambda: an.omega(0.5), "0.5"),
    (lambda: an.omega(float("nan")), "nan"),
    (lambda: an.theta_period(-2.0), "-2.0"),
    (lambda: an.wavelength(2.0, -1.0), "-1.0"),
    (lambda: an.radius_for_wavelength(2.0, 0.0), "0.0"),
    (lambda: an.sqrt_g0_from_omega(0.0), "0.0"),
    (lambda: an.strip_positions(np.zeros((1, 3)), 0.9, 1.0), "0.9"),
    (lambda: an.integrate_frame(np.cos, np.sin, [0, 1], r2_0=(1, 1, 0)), r"\[1. 1. 0.\]"),
    (lambda: an.integrate_frame(np.cos, np.sin, [1, 0]), r"sorted.*theta\[1\] = 0"),
    (lambda: an.integrate_frame(np.cos, np.sin, [[0, 1]]), r"1-D.*\(1, 2\)"),
])
def test_bad_input_raises(call, value):
    with pytest.raises(InputError, match=value):
        call()
