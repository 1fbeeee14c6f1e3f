"""Eq. `VAR4`, its periodic solutions and the numbers of Figs. `strip_comparison`,
`strip_comparison2`."""

import json
import math

import numpy as np
import pytest

from aseleaf import elastica as el
from aseleaf.continuum import PAPER_R
from aseleaf.errors import InputError
from aseleaf.shape import frame_positions

PAPER_IC = (-9.26053, 1.8129, -4.4599)  # caption of Fig. strip_comparison
THETA_1_2075 = 3.5514925207  # θf where E·200/L = 1.2075 (examples/elastica_branch.py)


@pytest.fixture(scope="module")
def paper():
    return el.integrate(*PAPER_IC)


@pytest.fixture(scope="module")
def exact():
    return el.shoot(4 / 3, math.pi)


def test_H_and_J_conserved_along_paper_solution(paper):
    assert paper.H_drift < 1e-9
    assert np.abs(paper.J(paper.grid())).max() < 1e-9  # Noether charge, zero on Fix 𝓡


def test_paper_initial_values_give_theta_f_and_sqrt_g0(paper):
    # second zero of ψ̇ (the first is at θf/2)
    assert el.integrate(*PAPER_IC).psidot_zeros() == pytest.approx([paper.theta_f / 2], abs=1e-3)
    assert round(paper.sqrt_g0, 4) == 1.3333
    # printed 3.1416; the rounded initial values give 3.14189 (dθf/dφ̇0 ≈ −3.2 and φ̇0 is
    # 1.1e-4 below the exact 1.81301), so the match is to 3e-4, not to the last digit
    assert abs(paper.theta_f - 3.1416) < 5e-4


def test_energy_1_3557(paper, exact):
    assert abs(exact.energy() - 1.3557) < 1e-4
    assert abs(paper.energy() - 1.3557) < 1e-4


def test_shoot_recovers_paper_initial_values(exact):
    assert exact.theta_f == pytest.approx(math.pi, abs=1e-12)
    assert exact.sqrt_g0 == pytest.approx(4 / 3, abs=1e-10)
    assert exact.max_periodicity_residual < 1e-9 and exact.H_drift < 1e-9
    # agreement to 1-4 units of the last printed digit (docs/paper_notes.md, "The shooting numbers")
    assert abs(exact.u4 - PAPER_IC[0]) < 3e-5
    assert abs(exact.phidot0 - PAPER_IC[1]) < 2e-4
    assert abs(exact.px - PAPER_IC[2]) < 4e-4


def test_VAR2a_second_derivative_of_r1(exact):
    """docs/paper_notes.md, "VAR2;a": r̂1″ = −(φ̇²+1)r̂1 − φ̇ψ̇ r̂2 + (φ̇′+ψ̇) r̂3 (Eq. `ode2`)."""
    th, h = np.linspace(0.3, 2.8, 11), 1e-4
    y, yp, ym = exact.state(th), exact.state(th + h), exact.state(th - h)
    r1, r2 = y[:, 3:6], y[:, 6:9]
    phi, psi = y[:, 2:3], y[:, 1:2]
    dphi = (yp[:, 2:3] - ym[:, 2:3]) / (2 * h)
    r1pp = (yp[:, 3:6] - 2 * r1 + ym[:, 3:6]) / h**2
    want = -(phi**2 + 1) * r1 - phi * psi * r2 + (dphi + psi) * np.cross(r1, r2)
    np.testing.assert_allclose(r1pp, want, atol=1e-6)


def test_solution_has_the_reversal_symmetry(paper):
    """𝓡: ψ̇ odd, φ̇ and u4 even, r̂1 → S r̂1, r̂2 → −S r̂2 about θ = 0 and θf/2."""
    sol = el.shoot(4 / 3, math.pi, guess=PAPER_IC)
    plain = el.integrate(sol.u4, sol.phidot0, sol.px)  # forward run, no mirror
    th = np.linspace(0.0, plain.theta_f, 101)
    y, y_rev = plain.state(th), plain.state(plain.theta_f - th)
    np.testing.assert_allclose(el._reflect(y_rev[:, :9].T).T, y[:, :9], atol=1e-9)


def analytic_state(theta, omega):
    """Eq. `vectors` (r̂1, r̂2) and Eq. `alpha` as a VAR4 state, for C1 = C2 = 1."""
    alpha = -(1 + omega**2) / 2
    w1 = omega / (1 + alpha)
    t0 = (1 - omega**2) / (1 + omega**2)
    c, s = np.cos(alpha * theta), np.sin(alpha * theta)
    r1 = [c**2 - s**2 * t0, (1 - c) * s * t0**2 - c * s * t0 - s,
          ((1 - c) * s * t0**2 - c * s * t0) * w1]
    r2 = [c * s * t0 + c * s, (c**2 - c) * t0**2 - s**2 * t0 + c,
          ((c**2 - c) * t0**2 - s**2 * t0) * w1]
    u4 = np.full_like(theta, alpha - 1.0)
    return np.vstack([u4, omega * s, omega * c, r1, r2]), alpha


@pytest.mark.parametrize("omega", [math.sqrt(3.0), 0.8, 1.6])
def test_analytic_solution_solves_VAR4_when_C1_equals_C2(omega):
    th = np.linspace(0.0, 3.0, 31)
    h = 1e-5
    y, alpha = analytic_state(th, omega)
    dy = (analytic_state(th + h, omega)[0] - analytic_state(th - h, omega)[0]) / (2 * h)
    f = np.column_stack([el.rhs(t, y[:, k], 0.0, 1.0, 1.0) for k, t in enumerate(th)])
    np.testing.assert_allclose(f, dy, atol=1e-8)
    # and integrating VAR4 from (C(α−1), ω, p_x = 0) reproduces it, for C = 2.5
    C = 2.5
    sqrt_g0 = 1 + 1 / omega**2
    u4, ph, px, theta_f = el.analytic_initial_values(sqrt_g0, C, C)
    assert (u4, ph, px) == pytest.approx((C * (alpha - 1), omega, 0.0))
    sol = el.integrate(u4, ph, px, C, C)
    assert sol.theta_f == pytest.approx(theta_f, rel=1e-10)
    assert sol.sqrt_g0 == pytest.approx(sqrt_g0, rel=1e-9)
    got = sol.state(th[th <= sol.theta_f])
    np.testing.assert_allclose(got[:, 1:9], y[1:, th <= sol.theta_f].T, atol=1e-9)
    np.testing.assert_allclose(got[:, 0], C * (alpha - 1), atol=1e-9)


def test_stm_jacobian_matches_finite_differences():
    mesh = el._Mesh(3)
    z = el._z_from_values(-9.26, 1.813, -4.46, 1.5, mesh, 2.0, 3.0, 1e-12, 1e-12)
    z = z + 1e-3 * np.random.default_rng(0).standard_normal(z.size)
    _, J = el._residual(z, mesh, 4 / 3, 2.0, 3.0, 1e-12, 1e-12)
    Jn = np.empty_like(J)
    for i in range(z.size):
        dz = np.zeros(z.size)
        dz[i] = 1e-6
        Fp = el._residual(z + dz, mesh, 4 / 3, 2.0, 3.0, 1e-12, 1e-12, jac=False)[0]
        Fm = el._residual(z - dz, mesh, 4 / 3, 2.0, 3.0, 1e-12, 1e-12, jac=False)[0]
        Jn[:, i] = (Fp - Fm) / 2e-6
    assert np.abs(J - Jn).max() < 1e-7


@pytest.mark.slow
def test_multiple_shooting_agrees_with_single(exact):
    multi = el.shoot(4 / 3, math.pi, segment_length=0.4)
    assert multi.segments == 4
    assert (multi.u4, multi.phidot0, multi.px) == pytest.approx(
        (exact.u4, exact.phidot0, exact.px), abs=1e-9)
    assert multi.energy() == pytest.approx(exact.energy(), rel=1e-10)


def test_frame_drives_frame_positions(exact):
    lam = exact.wavelength(PAPER_R)
    x_i = np.array([[0.0, 0.0, 0.0], [PAPER_R * exact.theta_f, 0.0, 0.0],
                    [PAPER_R * 0.7, 2.0, 0.5], [PAPER_R * (0.7 + exact.theta_f), 2.0, 0.5]])
    u_i3 = frame_positions(x_i, PAPER_R, lambda th: exact.frame(th, R=PAPER_R))
    np.testing.assert_allclose(u_i3[1] - u_i3[0], [lam, 0, 0], atol=1e-8)
    np.testing.assert_allclose(u_i3[3] - u_i3[2], [lam, 0, 0], atol=1e-8)
    assert lam == pytest.approx(150.0, rel=1e-10)  # 200 / (4/3)
    summary = json.loads(json.dumps(exact.todict()))
    assert summary["energy"] == pytest.approx(exact.energy())


@pytest.fixture(scope="module")
def branch(exact):
    seen = []
    sols = el.continuation(4 / 3, 2 * math.pi, start=exact, callback=seen.append, ds=0.2,
                           ds_max=0.6)
    return sols, seen


@pytest.mark.slow
def test_energy_per_length_falls_along_branch(branch):
    sols = branch[0]
    assert len(sols) >= 4 and sols[-1].theta_f >= 2 * math.pi
    e = [s.energy_per_length() for s in sols]
    assert all(b < a for a, b in zip(e, e[1:], strict=False))
    assert all(abs(s.sqrt_g0 - 4 / 3) < 1e-9 for s in sols)
    assert e[-1] < 0.8 * e[0]


@pytest.mark.slow
def test_theta_f_of_the_1_2075_figure(exact):
    sol = el.shoot(4 / 3, THETA_1_2075, guess=el.shoot(4 / 3, 1.1 * math.pi, guess=exact))
    assert abs(sol.energy() * 200 / sol.length() - 1.2075) < 1e-6
    assert abs(sol.energy() - 1.2075) > 0.1  # the total energy is not the figure's number


@pytest.mark.slow
def test_arclength_continuation_reports_each_solution(branch):
    sols, seen = branch
    assert seen == sols
    assert max(s.max_periodicity_residual for s in sols) < 1e-8
    assert max(s.segments for s in sols) >= 2  # re-meshed into multiple shooting on the way


def test_errors_name_the_bad_value():
    with pytest.raises(InputError, match="sqrt_g0 must exceed 1, got 0.5"):
        el.shoot(0.5, math.pi)
    with pytest.raises(InputError, match="theta_f must be positive, got -1"):
        el.shoot(4 / 3, -1.0)
    with pytest.raises(InputError, match="C1=0"):
        el.shoot(4 / 3, math.pi, C1=0.0)
    with pytest.raises(InputError, match="segment_length must be positive, got 0"):
        el.shoot(4 / 3, math.pi, segment_length=0.0)
    with pytest.raises(InputError, match="method"):
        next(el.iter_continuation(4 / 3, 4.0, method="euler"))
    with pytest.raises(InputError, match="phidot0 ≠ 0"):
        el.integrate(-9.26, 0.0, -4.46)
    with pytest.raises(el.ShootingError, match="zero"):
        el.integrate(*PAPER_IC, theta_max=2.0)
    sol = el.integrate(*PAPER_IC)
    with pytest.raises(InputError, match="theta must lie in"):
        sol.state([sol.theta_f + 1.0])
    assert issubclass(InputError, ValueError)


@pytest.mark.slow
def test_insert_continuation_takes_long_steps(branch):
    last = branch[0][-1]
    gen = el.iter_continuation(4 / 3, last.theta_f + 1.5, start=last, method="insert", ds=1.0)
    sols = list(gen)
    assert sols[0] is last and sols[-1].theta_f >= last.theta_f + 1.5 and len(sols) <= 3
    assert all(s.max_periodicity_residual < 1e-8 and abs(s.sqrt_g0 - 4 / 3) < 1e-9 for s in sols)
    assert sols[-1].energy_per_length() < last.energy_per_length()
