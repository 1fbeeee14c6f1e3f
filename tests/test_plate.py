"""aseleaf.plate: the thickness of L layers against the lattice's own moduli, and the energy
split, which must add up to Eq. energy2 exactly."""

import numpy as np
import pytest

import aseleaf
from aseleaf import plate
from aseleaf.lattice import LAYER_GAP
from aseleaf.metric import EdgeStretch


def _interior_energy(at, positions, X):
    """Energy of the atoms well inside a free sheet (away from its edges, whose bonds are
    missing) at ``positions``."""
    at.positions = positions
    e_i = at.get_potential_energies()
    inner = (np.abs(X[:, 0] - X[:, 0].mean()) < 10) & (np.abs(X[:, 1] - X[:, 1].mean()) < 4)
    return e_i[inner].sum()


@pytest.mark.parametrize("layers", [2, 3, 4, 6])
def test_moduli_ratio_is_the_lattice_bending_over_stretching(layers):
    """D/Y from the energies of a sheet stretched by ε along x and bent to curvature κ
    about y (the layers at their heights), both small, equals the closed form to 1e-3."""
    at = aseleaf.strip(60, 20, "1", layers=layers)
    X = at.get_array("material").copy()
    eps = kappa = 1e-4
    stretched = X * [1 + eps, 1, 1]
    x, z, R = X[:, 0] - X[:, 0].mean(), X[:, 2], 1 / kappa
    bent = X.copy()
    bent[:, 0], bent[:, 2] = (R + z) * np.sin(x / R), (R + z) * np.cos(x / R) - R
    ratio = (_interior_energy(at, bent, X) / _interior_energy(at, stretched, X)
             * (eps / kappa) ** 2)
    assert ratio == pytest.approx(plate.moduli_ratio(layers), rel=1e-3)


def test_thickness_is_the_papers_t_for_two_layers_and_grows_like_the_stack():
    assert plate.thickness(2) == pytest.approx(np.sqrt(2 / 3))
    assert plate.thickness(2, a=2.0) == pytest.approx(2 * np.sqrt(2 / 3))
    t = [plate.thickness(n) for n in (2, 3, 4, 6)]
    np.testing.assert_allclose(t, [0.8165, 1.3400, 1.8418, 2.8269], atol=1e-4)  # docstring
    # close to, not equal to, a stack of membranes alone (t² ∝ L² − 1)
    np.testing.assert_allclose(np.array(t) / t[0], np.sqrt((np.array([2, 3, 4, 6]) ** 2 - 1) / 3),
                               rtol=0.02)
    with pytest.raises(aseleaf.InputError, match="layers must be a whole number ≥ 2, got 1"):
        plate.thickness(1)


@pytest.mark.parametrize("layers", [2, 3, 4])
def test_energy_split_adds_up_to_the_calculator_energy(layers):
    at = aseleaf.strip(40, 10, EdgeStretch(2.0, 4.0), period=40.5, layers=layers,
                       origin="edge", noise=0.05, seed=1)
    split = plate.energy_split(at)
    assert split["total"] == pytest.approx(at.get_potential_energy(), rel=1e-12)
    assert all(v >= 0 for v in split.values())
    if layers == 2:
        assert split["remainder"] == pytest.approx(0.0, abs=1e-12 * split["total"])


def test_energy_split_of_pure_stretching_and_pure_bending():
    """A flat sheet stretched in its plane is all stretching; a flat sheet bent about y is
    all bending, up to the second-order stretching of its mid-surface."""
    at = aseleaf.strip(40, 10, "1", period=41.0, layers=3)  # uniformly stretched by 1/40
    s = plate.energy_split(at)
    assert s["bending"] < 1e-12 * s["stretching"] and s["remainder"] < 1e-12 * s["stretching"]
    at = aseleaf.strip(60, 20, "1", layers=3)
    X = at.get_array("material")
    R, x, z = 1e3, X[:, 0] - X[:, 0].mean(), X[:, 2]
    at.positions = np.column_stack([(R + z) * np.sin(x / R), X[:, 1], (R + z) * np.cos(x / R) - R])
    s = plate.energy_split(at)
    assert s["stretching"] < 1e-5 * s["bending"]
    # the interlayer bonds at the mid-height of two layers carry a ninth-ish of it
    assert 0 < s["interlayer"] < s["bending"]


def test_energy_split_at_rest_is_zero():
    at = aseleaf.strip(20, 6, "1", period=20.0, layers=4)
    assert plate.energy_split(at)["total"] == pytest.approx(0.0, abs=1e-20)
    assert LAYER_GAP == pytest.approx(np.sqrt(2 / 3))


def test_energy_split_needs_a_leaf_calculator():
    from ase import Atoms

    with pytest.raises(aseleaf.InputError, match="needs Atoms with a LeafCalculator"):
        plate.energy_split(Atoms("H2", positions=[[0, 0, 0], [1, 0, 0]]))
