"""Starting shapes: rows at their rest lengths (row_rest_lengths, the waves start)."""

import math

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf.errors import InputError
from aseleaf.lattice import row_rest_lengths
from aseleaf.starts import waves

FIG1 = M.Exponentials([(0.7, 12.0), (0.3, 36.0)])


def test_row_rest_lengths_are_nx_a_sqrt_gxx():
    at = aseleaf.strip(40, 6, FIG1, period=20.0, origin="edge")
    y_k, length_k, row_i = row_rest_lengths(at.calc.lattice)
    assert len(y_k) == 2 * 6  # the layers' rows are shifted in y: none shared
    np.testing.assert_allclose(length_k, 40 * FIG1.sqrt_gxx(y_k), rtol=1e-9)  # y to 1e-9
    np.testing.assert_allclose(y_k[row_i], at.arrays["material"][:, 1], atol=1e-9)


def _x_bonds(at):
    lat = at.calc.lattice
    X = lat.material_i3
    d_b3 = X[lat.j_b] - X[lat.i_b]
    along_x = (np.abs(d_b3[:, 1]) < 1e-9) & (np.abs(d_b3[:, 2]) < 1e-9)
    u_b3 = at.positions[lat.j_b] - at.positions[lat.i_b]
    u_b3[:, 0] -= at.cell[0, 0] * np.round(u_b3[:, 0] / at.cell[0, 0])  # nearest image
    return along_x, np.linalg.norm(u_b3, axis=1), np.sqrt(lat.rest2_b)


@pytest.mark.parametrize("modes", [[(3, 1.0, math.inf)], [(1, 0.3, 36.0), (3, 0.7, 12.0)],
                                   [(2, 1.0, 5.0), (3, 0.5, math.inf), (4, 0.2, 3.0)]])
def test_wave_start_puts_every_row_at_its_rest_length(modes):
    """Each row's length is its rest length; rows no longer than λ lie flat.

    A layer sits ±t/2 off the curve, so a single bond is shorter or longer by
    the bending strain ∓(t/2)κ, but over a period a graph turns by zero in all
    (∮κ ds = 0) and the row's total length is the curve's.
    """
    nx, ny, period = 90, 12, 30.0
    metric = M.Exponentials([(0.7, 4.0), (0.3, 12.0)])  # rows from 3λ down to 0.27λ
    at = aseleaf.strip(nx, ny, metric, period=period, origin="edge", noise=0)
    lat = at.calc.lattice
    at.positions = waves(at, modes=modes, seed=2)
    along_x, u_b, r_b = _x_bonds(at)
    y_k, length_k, row_i = row_rest_lengths(lat)
    row_b = row_i[lat.i_b]
    total_k = np.bincount(row_b[along_x], weights=u_b[along_x], minlength=len(y_k))
    long_k = length_k > period
    assert 3 <= long_k.sum() < len(y_k)
    # to 1%: the layers' chords of length a across the crests (t/2·κ up to 0.2 here)
    np.testing.assert_allclose(total_k[long_k], length_k[long_k], rtol=1e-2)
    # a row no longer than its period is laid flat, evenly spaced: compressed, not buckled
    short_i = ~long_k[row_i]
    np.testing.assert_allclose(at.positions[short_i, 2], at.arrays["material"][short_i, 2],
                               atol=1e-12)
    np.testing.assert_allclose(total_k[~long_k], period, rtol=1e-9)


def test_wave_start_is_periodic_and_seeded():
    at = aseleaf.strip(60, 6, FIG1, period=12.0, origin="edge", noise=0)
    a = waves(at, modes=[(2, 1.0, 10.0)], seed=0)
    np.testing.assert_array_equal(a, waves(at, modes=[(2, 1.0, 10.0)], seed=0))
    assert np.abs(a - waves(at, modes=[(2, 1.0, 10.0)], seed=1)).max() > 0.1
    at.positions = a
    e = at.get_potential_energy()
    at.positions[:, 0] += 12.0 * np.random.default_rng(0).integers(-2, 3, len(at))
    assert at.get_potential_energy() == pytest.approx(e, rel=1e-12)


def test_wave_start_rejects_bad_input():
    at = aseleaf.strip(12, 3, "1", period=10.0)
    with pytest.raises(InputError, match="triples"):
        waves(at, modes=[(0, 1.0, 10.0)])
    with pytest.raises(InputError, match="triples"):
        waves(at, modes=[])
    with pytest.raises(InputError, match="x-periodic strips"):
        waves(aseleaf.strip(12, 3, "1"), modes=[(1, 1.0, 1.0)])
