"""LeafCalculator (Eq. `energy2`): forces, stress, invariances, rest metric, continuum limit."""

import numpy as np
import pytest
from ase.calculators.calculator import PropertyNotImplementedError

import aseleaf
from aseleaf import continuum
from aseleaf import metric as M
from aseleaf.errors import InputError
from aseleaf.kernels.nearest_image import energy_forces_numpy

try:  # ase >= 3.24
    from ase.calculators.fd import calculate_numerical_forces, calculate_numerical_stress
except ImportError:  # ase 3.23, the floor in pyproject.toml: the same differences, on the calc
    def calculate_numerical_forces(atoms, eps):
        return atoms.calc.calculate_numerical_forces(atoms, d=eps)

    def calculate_numerical_stress(atoms, eps, voigt):
        return atoms.calc.calculate_numerical_stress(atoms, d=eps, voigt=voigt)


RANDOM_METRIC = M.Tensor(gxx="(1.1 + 0.05*sin(2*pi*x/12) - 0.02*y)**2", gxy="0.03*cos(y)",
                         gyy="1 + 0.01*y*y")


def _sheet(kind, seed=0, noise=0.15):
    if kind == "periodic":
        at = aseleaf.strip(12, 5, RANDOM_METRIC, period=10.5, noise=noise, seed=seed)
    elif kind == "free":
        at = aseleaf.strip(9, 4, RANDOM_METRIC, layers=3, noise=noise, seed=seed)
    else:
        at = aseleaf.cylinder(12, 4, M.Inverse(0.1), noise=noise, seed=seed)
    rng = np.random.default_rng(seed + 1)
    at.positions += 0.05 * rng.standard_normal(at.positions.shape)
    return at


@pytest.mark.parametrize("kind", ["periodic", "free", "cylinder"])
def test_forces_are_minus_the_energy_gradient(kind):
    """ASE's central differences, step 1e-6, to 2e-7·max|F| (max|F| = 4.5–11, E = 16–31):
    truncation O(h²) ≈ 1e-12 and round-off ≈ 1e-16·E/h ≈ 3e-9 are far below it, while a
    wrong term in the forces (a missing bond, a factor 2) is of order max|F|."""
    at = _sheet(kind)
    f = at.get_forces()
    assert np.abs(f).max() > 1e-2  # a strained sheet: the check is not trivially zero
    np.testing.assert_allclose(f, calculate_numerical_forces(at, eps=1e-6),
                               atol=2e-7 * np.abs(f).max())


@pytest.mark.parametrize("kind", ["periodic", "free"])
def test_stress_equals_cell_derivative(kind):
    """σ = (1/V) ∂E/∂ε by ASE's central differences in the strain, step 1e-6, to
    1e-7·max|σ| (max|σ| = 0.015–0.036 here: 1.5e-9–3.6e-9)."""
    at = _sheet(kind)
    s = at.get_stress(voigt=False)
    assert np.abs(s).max() > 1e-4
    num = calculate_numerical_stress(at, eps=1e-6, voigt=False)
    np.testing.assert_allclose(s, num, atol=1e-7 * np.abs(s).max() + 1e-12)


@pytest.mark.parametrize("kind", ["periodic", "free", "cylinder"])
def test_energy_invariant_under_rigid_motions(kind, check_rigid_motions):
    check_rigid_motions(_sheet(kind))


def test_energy_invariant_under_shifting_atoms_by_the_period(check_period_shifts):
    check_period_shifts(_sheet("periodic"))


@pytest.mark.parametrize("geometry", ["periodic", "free", "cylinder"])
def test_zero_energy_and_forces_at_the_rest_metric(geometry):
    if geometry == "periodic":
        at = aseleaf.strip(10, 4, "1", period=10.0, noise=0)
    elif geometry == "free":
        at = aseleaf.strip(10, 4, M.Exponentials([(1.0, 1e300)]), layers=3, noise=0)
    else:
        # a uniform metric scaled by c rests flat with every in-plane length ×c
        at = aseleaf.strip(10, 4, M.Tensor(gxx="1.21", gyy="1.21"), period=11.0, noise=0)
        at.positions[:, 1] *= 1.1  # x is already scaled by period/L = 1.1
    assert at.get_potential_energy() == pytest.approx(0.0, abs=1e-24)
    assert np.abs(at.get_forces()).max() < 1e-12


def test_numba_kernels_match_numpy_reference():
    at = _sheet("periodic")
    lat = at.calc.lattice
    e, f, v = energy_forces_numpy(at.positions, at.cell[0], lat.i_b, lat.j_b, lat.shift_b,
                                  lat.rest2_b)
    assert at.get_potential_energy() == pytest.approx(e, rel=1e-12)
    np.testing.assert_allclose(at.get_forces(), f, atol=1e-12 * np.abs(f).max())
    np.testing.assert_allclose(at.get_stress(), v / at.get_volume(), rtol=1e-10)


def test_per_atom_energies_sum_to_energy():
    at = _sheet("periodic")
    assert at.get_potential_energies().sum() == pytest.approx(at.get_potential_energy(), rel=1e-12)


def test_units_K_and_a():
    """E scales as 𝒦 and, for a sheet scaled with a, as 𝒦a³ (Eq. `energy2`)."""
    base = aseleaf.strip(8, 4, "1 - y/20", period=7.0, noise=0.1, seed=4)
    e1 = base.get_potential_energy()
    big = aseleaf.strip(8, 4, "1 - y/40", period=14.0, a=2.0, K=3.0, noise=0.1, seed=4)
    assert big.get_potential_energy() == pytest.approx(3.0 * 2.0**3 * e1, rel=1e-10)


def test_stress_refused_without_a_cell():
    at = aseleaf.cylinder(12, 3, "1")
    at.cell = np.zeros((3, 3))
    with pytest.raises(PropertyNotImplementedError):
        at.get_stress()


def test_atom_count_mismatch_is_an_error():
    at = aseleaf.strip(8, 4, "1", period=8.0)
    del at[0]
    with pytest.raises(InputError, match="has 64 atoms but the Atoms object has 63"):
        at.get_potential_energy()


def test_todict_rebuilds_the_calculator():
    at = _sheet("periodic")
    calc2 = aseleaf.LeafCalculator(**at.calc.todict())
    t = at.copy()
    t.calc = calc2
    assert t.get_potential_energy() == pytest.approx(at.get_potential_energy(), rel=1e-14)


def test_continuum_limit_matches_eq_continuum_energy():
    """Homogeneous strain of a periodic two-layer sheet: energy per atom = Eq. continuum_energy.

    The printed sign of 2ε_xy ε_xz in the 8√2 bracket is a typo; with ε = ½(FᵀF − 1)
    the lattice matches the corrected formula at any strain (docs/paper_notes.md,
    "continuum_energy: the sign in the 8√2 bracket").
    """
    rng = np.random.default_rng(11)
    for _ in range(5):
        F = np.eye(3) + 0.02 * rng.standard_normal((3, 3))
        at = aseleaf.strip(12, 10, "1", period=12.0, noise=0)
        X = at.get_array("material")
        at.positions = X @ F.T
        at.cell[0] = F @ np.array([12.0, 0, 0])
        rows = np.round((X[:, 1] - X[:, 1].min()) / (np.sqrt(3) / 2))
        interior = (rows >= 2) & (rows <= rows.max() - 3)
        e_atom = at.get_potential_energies()[interior].mean()
        eps = 0.5 * (F.T @ F - np.eye(3))
        assert e_atom == pytest.approx(continuum.energy_density(eps), rel=1e-9)
