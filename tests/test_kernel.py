"""The stencil kernel equals its NumPy twin (kernels.nearest_image) on random sheets."""

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf.kernels.nearest_image import energy_forces_numpy


def _random_tensor(rng):
    """A positive-definite tensor metric that varies with x and y."""
    a, b, c, k = rng.uniform(0.02, 0.08, 4)
    return M.Tensor(gxx=f"(1.1 + {a:.4f}*sin(2*pi*x/{rng.integers(3, 9)}) - {b / 4:.4f}*y)**2",
                    gxy=f"{c / 2:.4f}*cos({k:.3f}*x + y)", gyy=f"1 + {a / 5:.4f}*y*y")


def _random_y_metric(rng):
    kind = rng.integers(3)
    if kind == 0:
        return M.Exponentials([(rng.uniform(0.5, 0.8), rng.uniform(8, 15)),
                               (rng.uniform(0.2, 0.3), rng.uniform(20, 40))])
    if kind == 1:
        return M.Expression(f"1 - y/{rng.uniform(30, 60):.3f}")
    return M.Tensor(gxx=f"1.1 + {rng.uniform(0, 0.02):.4f}*y", gxy=f"{rng.uniform(0, 0.05):.4f}",
                    gyy="1")


def _sheet(geometry, layers, metric, rng):
    nx, ny = int(rng.integers(5, 14)), int(rng.integers(3, 8))
    origin = str(rng.choice(["center", "edge"]))
    if geometry == "cylinder":
        at = aseleaf.cylinder(nx, ny, metric, layers=layers, origin=origin, noise=0.1,
                              seed=int(rng.integers(1000)))
    else:
        period = float(rng.uniform(0.8, 1.0) * nx) if geometry == "periodic" else None
        at = aseleaf.strip(nx, ny, metric, period=period, layers=layers, origin=origin,
                           noise=0.1, seed=int(rng.integers(1000)))
    at.positions += 0.05 * rng.standard_normal(at.positions.shape)
    return at


def _twin(at):
    lat = at.calc.lattice
    cellx = at.cell[0] if at.pbc[0] else np.zeros(3)
    return energy_forces_numpy(at.positions, cellx, lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b,
                               K=at.calc.parameters["K"], a=lat.spec.a)


def _check(at, e, f, v, stress=True):
    at.calc.reset()
    assert at.get_potential_energy() == pytest.approx(e, rel=1e-12)
    np.testing.assert_allclose(at.get_forces(), f, rtol=0, atol=1e-12 * np.abs(f).max())
    if stress and at.cell.volume > 0:
        np.testing.assert_allclose(at.get_stress(), v / at.get_volume(), rtol=0,
                                   atol=1e-10 * np.abs(v).max() / at.get_volume())


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("geometry", ["periodic", "free", "cylinder"])
@pytest.mark.parametrize("layers", [2, 3, 4])
@pytest.mark.parametrize("x_dependent", [True, False])
def test_kernel_equals_the_numpy_twin(geometry, layers, x_dependent, seed):
    rng = np.random.default_rng([seed, layers, x_dependent, len(geometry)])
    metric = _random_tensor(rng) if x_dependent else _random_y_metric(rng)
    at = _sheet(geometry, layers, metric, rng)
    assert at.calc.lattice.by_row != x_dependent
    e, f, v = _twin(at)
    _check(at, e, f, v)
    # wrapped: whole periods added to random atoms, then atoms.wrap(); same energy and forces
    if at.pbc[0]:
        idx = rng.choice(len(at), size=len(at) // 3, replace=False)
        at.positions[idx] += np.outer(rng.integers(-3, 4, len(idx)), at.cell[0])
        _check(at, e, f, v)
        at.wrap()
        _check(at, e, f, v)
        e2, f2, v2 = _twin(at)  # the twin takes the nearest image of every bond
        assert e2 == pytest.approx(e, rel=1e-12)


@pytest.mark.parametrize("geometry", ["periodic", "free", "cylinder"])
def test_per_atom_energies_are_half_of_each_bond(geometry):
    rng = np.random.default_rng(7)
    at = _sheet(geometry, 3, _random_tensor(rng), rng)
    lat = at.calc.lattice
    cellx = at.cell[0] if at.pbc[0] else np.zeros(3)
    u = at.positions[lat.j_b] - at.positions[lat.i_b] + lat.shift_b[:, None] * cellx
    d2 = (np.einsum("bk,bk->b", u, u) - lat.rest2_b) ** 2
    e_i = 0.25 * (np.bincount(lat.i_b, d2, len(at)) + np.bincount(lat.j_b, d2, len(at)))
    np.testing.assert_allclose(at.get_potential_energies(), e_i, rtol=1e-12, atol=1e-15)
    e, f, _ = _twin(at)
    np.testing.assert_allclose(at.get_forces(), f, atol=1e-12 * np.abs(f).max())


def test_nearest_image_fallback_when_bonds_reach_half_the_period():
    """Bonds longer than λ/2 along the cell: every bond takes its nearest image, as the twin."""
    rng = np.random.default_rng(3)
    at = aseleaf.strip(8, 4, _random_tensor(rng), period=3.0, noise=0.0)
    at.positions += 0.6 * rng.standard_normal(at.positions.shape)
    e, f, v = _twin(at)
    _check(at, e, f, v)
    lat = at.calc.lattice
    u = at.positions[lat.j_b] - at.positions[lat.i_b] + lat.shift_b[:, None] * at.cell[0]
    u[:, 0] -= 3.0 * np.round(u[:, 0] / 3.0)
    stretch = np.sqrt(np.einsum("bk,bk->b", u, u) / lat.rest2_b).max()
    assert at.calc.max_stretch() == pytest.approx(stretch, rel=1e-12)


def test_max_stretch_is_the_largest_bond_ratio():
    rng = np.random.default_rng(5)
    for metric in (_random_tensor(rng), _random_y_metric(rng)):
        at = _sheet("periodic", 3, metric, rng)
        assert at.calc.max_stretch() == 1.0  # before any calculation
        at.get_forces()
        lat = at.calc.lattice
        u = at.positions[lat.j_b] - at.positions[lat.i_b] + lat.shift_b[:, None] * at.cell[0]
        stretch = np.sqrt(np.einsum("bk,bk->b", u, u) / lat.rest2_b).max()
        assert at.calc.max_stretch() == pytest.approx(stretch, rel=1e-12)


def test_the_calculator_keeps_no_per_bond_array():
    at = aseleaf.strip(60, 10, "0.7*exp(-y/12) + 0.3*exp(-y/36)", period=49.0, origin="edge")
    at.get_forces()
    at.get_stress()
    n_bonds = at.calc.lattice.n_bonds
    arrays = [v for v in vars(at.calc).values() if isinstance(v, np.ndarray)]
    arrays += [v for v in vars(at.calc.lattice).values() if isinstance(v, np.ndarray)]
    arrays += [v for d in (at.calc.__dict__.get("_scratch", {}),) for v in d.values()]
    assert all(len(a) < n_bonds for a in arrays)


def test_the_old_kernels_name_still_imports_with_a_deprecation_warning(moved_module_warns):
    """aseleaf._kernels moved to the aseleaf.kernels subpackage: for one release the old name
    gives the same objects and one DeprecationWarning."""
    assert moved_module_warns("aseleaf._kernels", "aseleaf.kernels", "aseleaf.kernels") == 1
