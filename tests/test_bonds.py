"""Bonds by index arithmetic (aseleaf.lattice) against a general neighbour search."""

import itertools

import numpy as np
import pytest

from aseleaf import metric as M
from aseleaf.lattice import SheetSpec, build_lattice, material_bonds, material_positions

SHAPES = [(3, 2), (4, 3), (5, 4), (6, 5)]  # odd and even nx and ny
CASES = list(itertools.product(["free", "periodic", "cylinder"], [2, 3, 4], ["center", "edge"],
                               SHAPES))


def _spec(geometry, layers, origin, nx, ny, a=1.0):
    if geometry == "cylinder":
        return SheetSpec(nx=nx, ny=ny, layers=layers, geometry="cylinder", origin=origin, a=a)
    return SheetSpec(nx=nx, ny=ny, layers=layers, origin=origin, a=a,
                     period=0.9 * nx * a if geometry == "periodic" else None)


def _searched_bonds(spec, X):
    """(i, j, shift) of every pair closer than 1.2a, by ASE's neighbour list (i < j)."""
    from ase.neighborlist import primitive_neighbor_list

    L = spec.material_length
    lo = X.min(axis=0) - spec.a
    span = np.ptp(X, axis=0) + 2 * spec.a
    cell = np.diag([L if spec.periodic else span[0], span[1], span[2]])
    pos = X - np.where(spec.periodic, [0.0, lo[1], lo[2]], lo)
    i, j, S = primitive_neighbor_list("ijS", [spec.periodic, False, False], cell, pos,
                                      1.2 * spec.a, self_interaction=False)
    keep = i < j
    return {(int(a), int(b), int(s)) for a, b, s in zip(i[keep], j[keep], S[keep, 0],
                                                         strict=True)}


@pytest.mark.parametrize("geometry, layers, origin, shape", CASES)
def test_bonds_are_those_of_a_neighbour_search(geometry, layers, origin, shape):
    spec = _spec(geometry, layers, origin, *shape)
    X, layer_i = material_positions(spec)
    i_b, j_b, shift_b, delta_b3 = material_bonds(spec, X)
    found = set(zip(i_b.tolist(), j_b.tolist(), shift_b.tolist(), strict=True))
    assert len(found) == len(i_b)  # no bond twice
    assert found == _searched_bonds(spec, X)
    assert np.all(i_b < j_b)
    np.testing.assert_allclose(np.linalg.norm(delta_b3, axis=1), spec.a, rtol=1e-12)
    assert np.array_equal(layer_i, np.repeat(np.arange(layers), shape[0] * shape[1]))


@pytest.mark.parametrize("geometry", ["free", "periodic", "cylinder"])
@pytest.mark.parametrize("metric, by_row", [
    (M.Exponentials([(0.7, 12.0), (0.3, 36.0)]), True),
    (M.Expression("1 - y/30"), True),
    (M.Tensor(gxx="1.1 + 0.01*y", gxy="0.02", gyy="1"), True),
    (M.Expression("1 + 0.1*sin(2*pi*x/7) - y/40"), False),
    (M.Tensor(gxx="(1.1 + 0.05*sin(2*pi*x/5) - 0.02*y)**2", gxy="0.03*cos(x + y)",
              gyy="1 + 0.01*y*y"), False),
])
def test_rest_lengths_are_the_metric_at_the_bond_midpoints(geometry, metric, by_row):
    """rest2_b = Δ·g(mid)·Δ, the metric at the bond midpoint (x mod L), per row or per bond."""
    spec = _spec(geometry, 3, "center", 7, 5, a=1.3)
    lat = build_lattice(spec, metric)
    X = lat.material_i3
    i_b, j_b, shift_b, delta_b3 = material_bonds(spec, X)
    mid = X[i_b] + 0.5 * delta_b3
    if spec.periodic:
        mid[:, 0] %= spec.material_length
    expected = metric.rest_length2(mid[:, 0], mid[:, 1], delta_b3)
    np.testing.assert_allclose(lat.rest2_b, expected, rtol=1e-13)
    assert lat.n_bonds == len(i_b)
    assert np.array_equal(lat.i_b, i_b) and np.array_equal(lat.j_b, j_b)
    assert np.array_equal(lat.shift_b, shift_b)
    assert lat.by_row == by_row  # per (layer, row, direction) exactly when g is of y alone


def test_lattice_keeps_no_per_bond_array_for_a_metric_of_y():
    spec = SheetSpec(nx=600, ny=60, period=49.0, origin="edge")
    lat = build_lattice(spec, M.Expression("0.7*exp(-y/12) + 0.3*exp(-y/36)"))
    assert lat.by_row and lat.rest.nbytes < 8 * 6 * 2 * 60 + 64
    assert lat.n_bonds == 320_400


def test_metric_failure_names_the_row():
    spec = SheetSpec(nx=10, ny=30, origin="center")
    with pytest.raises(M.MetricError, match=r"at material row y = "):
        build_lattice(spec, M.Expression("1 - y/10"))
    with pytest.raises(M.MetricError, match="not positive definite"):
        build_lattice(spec, M.Tensor(gxy="3"))
