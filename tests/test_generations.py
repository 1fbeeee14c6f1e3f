"""aseleaf.generations on strips laid on known waves: the modes, amplitudes and generations
they were given, whatever the strip's rotation about x."""

import numpy as np
import pytest

import aseleaf
from aseleaf import generations as gen
from aseleaf.lattice import ROW

NX, NY = 64, 20


def _laid(m_of_row, amp_of_row, layers=2, angle=0.0):
    """A strip whose row j is laid on z = A_j cos(2π m_j x/λ) (every layer at its height),
    then turned by ``angle`` degrees about x."""
    at = aseleaf.strip(NX, NY, "1", period=float(NX), layers=layers, origin="edge")
    X = at.get_array("material")
    j = np.floor((X[:, 1] - X[:, 1].min()) / ROW + 1e-9).astype(int)  # odd layers: +a/√3
    m, A = np.asarray(m_of_row)[j], np.asarray(amp_of_row)[j]
    pos = X.copy()
    pos[:, 2] += A * np.cos(2 * np.pi * m * X[:, 0] / NX)
    c, s = np.cos(np.radians(angle)), np.sin(np.radians(angle))
    pos[:, 1], pos[:, 2] = c * pos[:, 1] - s * pos[:, 2], s * pos[:, 1] + c * pos[:, 2]
    at.positions = pos
    return at


TWO = ([4] * 8 + [2] * 12, [1.0] * 8 + [0.5] * 12)


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0])
def test_modes_and_amplitudes_of_rows_laid_on_waves(angle):
    at = _laid(*TWO, angle=angle)
    y_j, amp_jm = gen.row_spectrum(at)
    np.testing.assert_allclose(np.diff(y_j), ROW)  # material y of the mid-surface rows
    np.testing.assert_allclose(amp_jm[:8, 4], 1.0, rtol=1e-12)
    np.testing.assert_allclose(amp_jm[8:, 2], 0.5, rtol=1e-12)
    rows = gen.dominant_modes(at)
    assert rows["m"].tolist() == TWO[0]


@pytest.mark.parametrize("layers", [2, 3])
def test_generations_and_edge_waves(layers):
    at = _laid(*TWO, layers=layers)
    g = gen.generations(at)
    assert [(x.m, x.first, x.last) for x in g] == [(4, 0, 7), (2, 8, 19)]
    assert g[1].amplitude == pytest.approx(0.5)
    w = gen.edge_waves(at)
    assert w["edge_mode"] == 4 and w["n_generations"] == 2 and w["generations"] == [4, 2]
    assert w["edge_wavelength"] == pytest.approx(NX / 4)
    assert w["edge_amplitude"] == pytest.approx(1.0, rel=1e-9)
    assert w["transitions"] == [pytest.approx(g[1].y0)]


def test_a_short_run_joins_the_generation_before_it_and_flat_rows_are_mode_0():
    m = [6] * 6 + [3] * 2 + [6] * 4 + [2] * 8   # two rows of 3 at a change: noise
    A = [1.0] * 12 + [0.05] * 8                # the last rows below the floor: flat
    g = gen.generations(_laid(m, A))
    assert [(x.m, x.first, x.last) for x in g] == [(6, 0, 11), (0, 12, 19)]
    w = gen.edge_waves(_laid(m, A))
    assert w["n_generations"] == 1 and w["generations"] == [6, 0]


def test_a_flat_edge_has_no_wavelength_and_cylinders_are_refused():
    w = gen.edge_waves(_laid([1] * NY, [0.0] * NY))
    assert w["edge_mode"] == 0 and w["edge_wavelength"] is None and w["n_generations"] == 0
    cyl = aseleaf.cylinder(24, 4, "1")
    with pytest.raises(aseleaf.InputError, match="x-periodic strip"):
        gen.row_spectrum(cyl)
    with pytest.raises(aseleaf.InputError, match="min_rows must be a whole number ≥ 1, got 0"):
        gen.generations(_laid(*TWO), min_rows=0)


def test_a_slow_undulation_does_not_hide_the_waves_on_it():
    """Rows laid on 10 cos(2πx/λ) + 6 cos(10πx/λ): |d̂_1| is the largest, but the row has
    five folds a period, and its slope's strongest mode is 5 (5·6 > 1·10)."""
    at = aseleaf.strip(NX, NY, "1", period=float(NX), layers=2, origin="edge")
    X = at.get_array("material")
    pos = X.copy()
    pos[:, 2] += (10 * np.cos(2 * np.pi * X[:, 0] / NX) + 6 * np.cos(10 * np.pi * X[:, 0] / NX))
    at.positions = pos
    _, amp_jm = gen.row_spectrum(at)
    assert amp_jm[0, 1] == pytest.approx(10) and amp_jm[0, 5] == pytest.approx(6)
    rows = gen.dominant_modes(at)
    assert set(rows["m"]) == {5} and rows["amplitude"] == pytest.approx(6)
