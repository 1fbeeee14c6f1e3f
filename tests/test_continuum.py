"""Eq. `strain`, Eq. `continuum_energy` and the strip energies of Sec. IX."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from aseleaf.continuum import (
    PAPER_R,
    PAPER_W,
    dominant_energy,
    dominanta_energy,
    energy_density,
    min1_energy,
    strain,
    strip_energy_scale,
    two_layer_thickness,
)
from aseleaf.errors import InputError

rng = np.random.default_rng(7)


def random_strain(n=20):
    e_n33 = 0.1 * rng.standard_normal((n, 3, 3))
    return 0.5 * (e_n33 + np.swapaxes(e_n33, 1, 2))


def rotate(Q, e_n33):
    return np.einsum("ia,nab,jb->nij", Q, e_n33, Q)


def test_strain_spot_values():
    eps = strain(np.diag([2.0, 1.0, 1.0]), np.eye(3))
    assert eps[0, 0] == pytest.approx(1.5) and np.count_nonzero(eps) == 1
    g0 = 16 / 9  # flat sheet, stretched metric: ε_xx = (1 − g0)/2
    assert strain(np.eye(3), np.diag([g0, 1, 1]))[0, 0] == pytest.approx((1 - g0) / 2)
    shear = np.eye(3)
    shear[0, 1] = 0.2  # u^x = x + 0.2 y: ε_xy = 0.1, ε_yy = 0.02
    eps = strain(shear, np.eye(3))
    assert eps[0, 1] == pytest.approx(0.1) and eps[1, 1] == pytest.approx(0.02)


def test_strain_of_rigid_rotation_is_zero():
    Q_n33 = Rotation.random(10, random_state=1).as_matrix()
    assert np.abs(strain(Q_n33, np.eye(3))).max() < 1e-15


def test_strain_rejects_bad_shape():
    with pytest.raises(InputError, match=r"shape \(\.\.\., 3, 3\), got \(2, 2\)"):
        strain(np.eye(2), np.eye(3))


def test_zero_strain_has_zero_energy():
    assert energy_density(np.zeros((3, 3))) == 0.0


def test_isotropic_strain_by_hand():
    # bracket = 19(2e)² + 38(2e²) + 32e² + 16(2e)e = 216e², times 𝒦a³/24 = 9e² 𝒦a³
    e = 0.03
    assert energy_density(e * np.eye(3)) == pytest.approx(9 * e**2, rel=1e-14)
    assert energy_density(e * np.eye(3), K=2.0, a=3.0) == pytest.approx(54 * 9 * e**2)


def test_coupling_sign_spot_value():
    # ε_xy = ε_xz = 1: 38·2 + 32 + 8√2(−2·1·1) = 108 − 16√2 (the corrected "−", docs/paper_notes.md)
    eps = np.zeros((3, 3))
    eps[0, 1] = eps[1, 0] = eps[0, 2] = eps[2, 0] = 1.0
    assert energy_density(eps) == pytest.approx((108 - 16 * math.sqrt(2)) / 24)
    eps = np.zeros((3, 3))
    eps[1, 2] = eps[2, 1] = 1.0
    eps[1, 1] = 1.0  # ε_yy = ε_yz = 1: 19 + 38 + 32 + 8√2
    assert energy_density(eps) == pytest.approx((89 + 8 * math.sqrt(2)) / 24)


def test_threefold_rotation_invariance():
    """The two-layer lattice has a 120° axis along z: the energy must not change."""
    e_n33 = random_strain()
    Q = Rotation.from_euler("z", 120, degrees=True).as_matrix()
    np.testing.assert_allclose(energy_density(rotate(Q, e_n33)), energy_density(e_n33),
                               rtol=1e-12)
    # the printed "+2ε_xy ε_xz" would break it: the sign matters here
    def printed(e):
        return energy_density(e) + 8 * math.sqrt(2) / 24 * 4 * e[:, 0, 1] * e[:, 0, 2]

    assert np.abs(printed(rotate(Q, e_n33)) - printed(e_n33)).max() > 1e-4


def test_other_lattice_symmetries():
    e_n33 = random_strain()
    E = energy_density(e_n33)
    for Q in (np.diag([-1.0, 1, 1]), np.diag([1.0, -1, -1])):  # mirror x; 2-fold about x
        np.testing.assert_allclose(energy_density(rotate(Q, e_n33)), E, rtol=1e-12)
    # a 90° turn about z is not a symmetry (only the 8√2 coupling notices)
    Q = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    assert np.abs(energy_density(rotate(Q, e_n33)) - E).max() > 1e-4


def test_in_plane_isotropy():
    e_n33 = random_strain()
    e_n33[:, 2, :] = e_n33[:, :, 2] = 0.0
    Q = Rotation.from_euler("z", 37, degrees=True).as_matrix()
    np.testing.assert_allclose(energy_density(rotate(Q, e_n33)), energy_density(e_n33),
                               rtol=1e-12)


def analytic(n=4001):
    """Eq. `alpha` at √g0 = 4/3: ω² = 3, α = −2, θ ∈ [0, π]."""
    theta = np.linspace(0.0, math.pi, n)
    omega, alpha = math.sqrt(3.0), -2.0
    return omega * np.cos(alpha * theta), omega * np.sin(alpha * theta), theta


def test_paper_1_3571_from_analytic_solution():
    phi, psi, theta = analytic()
    t = two_layer_thickness()
    E = dominant_energy(phi, psi, theta, t=t, w=PAPER_W, R=PAPER_R)
    assert abs(E - 1.3571) < 1e-4
    assert strip_energy_scale(t, PAPER_W, PAPER_R) * min1_energy(phi, psi, theta) == (
        pytest.approx(E, rel=1e-12))
    assert min1_energy(phi, psi, theta, 2.0, 3.0) == pytest.approx(3.75 * math.pi, rel=1e-10)


def test_dominanta_reduces_to_dominant_at_g0_1():
    phi, psi, theta = analytic()
    kw = dict(t=0.8, w=9.0, R=50.0)
    Ea = dominanta_energy(phi, psi, theta, 1.0, **kw)
    assert Ea == pytest.approx(dominant_energy(phi, psi, theta, **kw), rel=1e-14)
    # pure bending: 2g0²φ̇² over dx = R dθ/√g0 gives a factor g0^(3/2)
    g0 = 1.7
    zero = np.zeros_like(psi)
    ratio = dominanta_energy(phi, zero, theta, g0, **kw) / dominant_energy(phi, zero, theta, **kw)
    assert ratio == pytest.approx(g0**1.5, rel=1e-12)


def test_two_layer_thickness():
    assert two_layer_thickness(1.7) ** 2 == pytest.approx(2 * 1.7**2 / 3)


def test_strip_energy_rejects_bad_input():
    phi, psi, theta = analytic(11)
    with pytest.raises(InputError, match="match theta"):
        dominant_energy(phi[:-1], psi, theta, 1.0, 1.0, 1.0)
    with pytest.raises(InputError, match="R must be positive, got 0.0"):
        strip_energy_scale(1.0, 1.0, 0.0)
    with pytest.raises(InputError, match="g0 must be positive, got -1"):
        dominanta_energy(phi, psi, theta, -1.0, 1.0, 1.0, 1.0)
