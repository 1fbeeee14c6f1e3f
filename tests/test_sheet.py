"""aseleaf.sheet: strip, cylinder and make_sheet — the Atoms (order, tags, material array,
cell, pbc), the calculator's parameters, the start and its options, and the errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import aseleaf
from aseleaf import contact
from aseleaf import metric as M
from aseleaf.errors import InputError
from aseleaf.lattice import LAYER_GAP, LAYER_SHIFT, ROW, SheetSpec
from aseleaf.sheet import make_sheet


@pytest.mark.parametrize("nx, ny, layers, origin", [(8, 3, 2, "center"), (5, 4, 3, "edge"),
                                                    (3, 2, 4, "center")])
def test_a_strip_is_ordered_layer_row_column_with_its_material_array(nx, ny, layers, origin):
    at = aseleaf.strip(nx, ny, "1", layers=layers, origin=origin, a=0.5)
    assert len(at) == nx * ny * layers and set(at.get_chemical_symbols()) == {"C"}
    X = at.get_array("material")
    np.testing.assert_array_equal(at.get_tags(), np.repeat(np.arange(layers), nx * ny))
    grid = X.reshape(layers, ny, nx, 3)
    np.testing.assert_allclose(np.diff(grid[..., 0], axis=2), 0.5, rtol=1e-14)  # columns: a
    np.testing.assert_allclose(np.diff(grid[:, :, 0, 1], axis=1), 0.5 * ROW, rtol=1e-14)
    np.testing.assert_allclose(np.diff(grid[:, 0, 0, 2]), 0.5 * LAYER_GAP, rtol=1e-14)
    y = X[:, 1]
    if origin == "edge":
        assert y.min() == 0.0
    else:
        assert abs(y.mean()) < 1e-14
    np.testing.assert_array_equal(at.positions, X)  # free ends: flat, at rest, no noise


@pytest.mark.parametrize("period", [None, 6.0, 9])
def test_a_strips_cell_and_pbc(period):
    nx, ny, layers, a = 8, 3, 2, 1.0
    at = aseleaf.strip(nx, ny, "1", period=period, layers=layers, a=a)
    span_y = ((ny - 1) * ROW + LAYER_SHIFT) * a + 10 * a
    span_z = (layers - 1) * LAYER_GAP * a + 10 * a
    # free ends: the x span, (nx - 1/2) a as odd rows are shifted by a/2, and 10 a
    length = (nx - 0.5) * a + 10 * a if period is None else period
    width = max(span_y, span_z)
    np.testing.assert_allclose(at.cell.array, np.diag([length, width, width]), rtol=1e-14)
    assert list(at.pbc) == [period is not None, False, False]
    if period is not None:  # the flat start: compressed uniformly into the period
        X = at.get_array("material")
        np.testing.assert_allclose(at.positions[:, 0], X[:, 0] * period / (nx * a), rtol=1e-14)
        np.testing.assert_array_equal(at.positions[:, 1:], X[:, 1:])


def test_a_cylinder_is_rolled_at_its_radius_about_z():
    nx, ny, a = 12, 3, 1.0
    at = aseleaf.cylinder(nx, ny, "1", layers=3)
    X = at.get_array("material")
    R = nx * a / (2 * math.pi)
    np.testing.assert_allclose(np.hypot(at.positions[:, 0], at.positions[:, 1]), R + X[:, 2],
                               rtol=1e-13)
    np.testing.assert_allclose(np.arctan2(at.positions[:, 1], at.positions[:, 0]) % (2 * math.pi),
                               (X[:, 0] / R) % (2 * math.pi), atol=1e-12)
    np.testing.assert_array_equal(at.positions[:, 2], X[:, 1])
    assert X[:, 1].min() == 0.0  # origin "edge" by default: y = 0 is the rim
    d = nx * a / math.pi + 10 * a
    np.testing.assert_allclose(at.cell.array, np.diag([d, d, (ny - 1) * ROW + LAYER_SHIFT + 10]),
                               rtol=1e-14)
    assert not any(at.pbc)
    assert at.calc.parameters["sheet"]["geometry"] == "cylinder"


def test_the_calculator_carries_the_sheet_metric_K_and_contact():
    at = aseleaf.strip(8, 3, "1 - y/30", period=7.0, K=2.5, a=1.5, contact={"radius": 0.9})
    p = at.calc.parameters
    assert p["sheet"] == {"nx": 8, "ny": 3, "layers": 2, "geometry": "strip", "period": 7.0,
                          "origin": "center", "a": 1.5}
    assert p["metric"] == {"kind": "expression", "sqrt_gxx": "1 - y/30"}
    assert p["K"] == 2.5
    assert p["contact"] == {"radius": 0.9, "stiffness": 1.0, "exclusion": 6.0, "skin": 0.75}
    assert aseleaf.cylinder(12, 3, "1", contact=True).calc.parameters["contact"] == \
        contact.resolve(True)
    assert aseleaf.strip(8, 3, "1").calc.parameters["contact"] is None


@pytest.mark.parametrize("metric", ["1 - y/30", {"sqrt_gxx": "1 - y/30"},
                                    {"kind": "expression", "sqrt_gxx": "1 - y/30"},
                                    M.parse("1 - y/30")])
def test_a_metric_may_be_a_string_a_dict_or_a_metric(metric):
    at = aseleaf.strip(8, 3, metric, period=7.0)
    assert at.calc.parameters["metric"] == {"kind": "expression", "sqrt_gxx": "1 - y/30"}


def test_make_sheet_is_what_strip_and_cylinder_build():
    spec = SheetSpec(nx=8, ny=3, period=7.0)
    a, b = make_sheet(spec, "1 - y/30", noise=0.01, seed=4), aseleaf.strip(
        8, 3, "1 - y/30", period=7.0, noise=0.01, seed=4)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.cell.array, b.cell.array)
    assert a.calc.parameters == b.calc.parameters
    cyl = SheetSpec(nx=12, ny=3, geometry="cylinder", origin="edge")
    np.testing.assert_array_equal(make_sheet(cyl, "1").positions,
                                  aseleaf.cylinder(12, 3, "1").positions)


@pytest.mark.parametrize("seed", [0, 7])
def test_noise_is_seeded_and_only_moves_z(seed):
    a = aseleaf.strip(8, 3, "1", period=8.0, noise=0.02, seed=seed)
    b = aseleaf.strip(8, 3, "1", period=8.0, noise=0.02, seed=seed)
    flat = aseleaf.strip(8, 3, "1", period=8.0)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.positions[:, :2], flat.positions[:, :2])
    dz = a.positions[:, 2] - flat.positions[:, 2]
    assert np.all(dz != 0) and np.abs(dz).max() < 0.1
    other = aseleaf.strip(8, 3, "1", period=8.0, noise=0.02, seed=seed + 1)
    assert not np.array_equal(other.positions, a.positions)


def test_a_start_and_its_options_are_passed_through():
    at = aseleaf.strip(40, 6, "0.7*exp(-y/4) + 0.3*exp(-y/12)", period=30.0, origin="edge",
                       start="waves", modes=[(3, 0.7, 4.0)], seed=2)
    from aseleaf import starts

    flat = aseleaf.strip(40, 6, "0.7*exp(-y/4) + 0.3*exp(-y/12)", period=30.0, origin="edge")
    np.testing.assert_array_equal(at.positions,
                                  starts.waves(flat, modes=[(3, 0.7, 4.0)], seed=2))


@pytest.mark.parametrize("build, message", [
    (lambda: aseleaf.strip(2, 3, "1"), "nx must be an integer ≥ 3, got 2"),
    (lambda: aseleaf.strip(8, 3, "1", layers=1, origin="top"),
     "layers must be an integer ≥ 2, got 1; origin must be one of center, edge, got 'top'"),
    (lambda: aseleaf.strip(8, 3, "1", period=0.0),
     "period must be a positive number (the x period λ), got 0.0"),
    (lambda: aseleaf.strip(8, 3, "1", a=-1.0), "a must be a positive number, got -1.0"),
    (lambda: aseleaf.strip(8, 3, "1", start="taper"),
     "the 'taper' start is for cylinders, not this strip; starts for it: flat"),
    (lambda: aseleaf.strip(8, 3, "1", start="waves"),
     "the 'waves' start is for x-periodic strips (give a period), not this strip; starts for "
     "it: flat"),
    (lambda: aseleaf.strip(8, 3, "1", period=8.0, bogus=1),
     "the 'flat' start has no option 'bogus'; its options are noise, seed"),
    (lambda: aseleaf.cylinder(12, 3, "1", start="analytic"),
     "the 'analytic' start is for x-periodic strips (give a period), not this cylinder; starts "
     "for it: flat, taper"),
    (lambda: aseleaf.strip(8, 3, "1", contact={"radius": 5.0}),
     "contact.radius = 5 must be below contact.exclusion = 4"),
    (lambda: make_sheet(SheetSpec(nx=8, ny=3), "1", start="spiral"),
     "unknown start 'spiral'; valid starts are flat, analytic, taper, waves, elastica, refine"),
])
def test_bad_arguments_name_the_value_and_what_is_valid(build, message):
    with pytest.raises(InputError) as info:
        build()
    assert str(info.value).startswith(message)


def test_a_metric_not_positive_definite_on_the_sheet_is_refused_before_atoms_are_made():
    with pytest.raises(M.MetricError, match=r"√g_xx = .* at material row y = "):
        aseleaf.strip(8, 30, "1 - y/10")
    with pytest.raises(M.MetricError, match="unknown name 'q'"):
        aseleaf.cylinder(12, 3, "q*y")
