"""The L/λ = 4/3 strip of Fig. `strip_comparison` (figures: test_figures.py), shoot/paper CLI."""

import json
import math

import numpy as np
import pytest

from aseleaf import analytic, paper, starts, strips
from aseleaf.cli import main


def test_paper_strip_geometry():
    s = strips.PAPER
    assert (s.L, s.period, s.R) == pytest.approx((200.0, 150.0, 200 / math.pi))
    assert s.w == pytest.approx(11 * math.sqrt(3 / 4)) and s.t**2 == pytest.approx(2 / 3)


def test_analytic_and_euler_lagrange_energies_match_the_paper():
    assert strips.analytic_energy() == pytest.approx(1.3571, abs=5e-5)
    sol = strips.euler_lagrange()
    assert sol.energy() == pytest.approx(1.3557, abs=5e-5)
    assert (sol.u4, sol.phidot0, sol.px) == pytest.approx((-9.26053, 1.8129, -4.4599), abs=5e-4)


def test_euler_lagrange_shape_on_the_lattice_is_periodic():
    at = strips.sheet()
    sol = strips.euler_lagrange()
    pos = strips.el_positions(at, sol)
    X = at.get_array("material")
    # the centre line advances by exactly λ over the material length L
    l0 = sol.frame(np.array([0.0]), strips.PAPER.R)[0][0]
    l1 = sol.frame(np.array([strips.PAPER.L / strips.PAPER.R]), strips.PAPER.R)[0][0]
    assert l1 - l0 == pytest.approx([150.0, 0.0, 0.0], abs=1e-6)
    assert np.isfinite(pos).all()
    # u = l + r̂2 y + r̂3 z with an orthonormal frame: each atom sits √(y² + z²) off the line
    l_i3 = sol.frame(X[:, 0] / strips.PAPER.R, strips.PAPER.R)[0]
    np.testing.assert_allclose(np.linalg.norm(pos - l_i3, axis=1), np.hypot(X[:, 1], X[:, 2]),
                               atol=1e-9)
    # the lattice shape itself: the same atoms one material length on sit one λ further
    on = at.copy()
    on.set_array("material", X + [strips.PAPER.L, 0.0, 0.0])
    np.testing.assert_allclose(strips.el_positions(on, sol) - pos,
                               np.tile([150.0, 0.0, 0.0], (len(at), 1)), atol=1e-6)


def test_centre_curve_of_the_analytic_start_follows_l_theta():
    at = strips.sheet()
    at.positions = starts.analytic(at)
    c = strips.centre_curve(at)
    theta = (np.arange(len(c)) + 0.25) / strips.PAPER.R
    l_ref = analytic.oscillating_solution(theta, analytic.omega(4 / 3), strips.PAPER.R).l_m3
    # the cross-section mean sits within w²/R of the centre line
    assert np.abs(c[:, 1:] - c[:, 1:].mean(0) - (l_ref[:, 1:] - l_ref[:, 1:].mean(0))).max() < (
        strips.PAPER.w**2 / strips.PAPER.R)


def test_cli_shoot_json(capsys):
    assert main(["shoot", "--sqrt-g0", "4/3", "--theta-f", "pi", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["energy"] == pytest.approx(1.3557, abs=5e-5)
    assert d["sqrt_g0"] == pytest.approx(4 / 3, abs=1e-9)


@pytest.mark.parametrize("args, match", [
    (["--sqrt-g0", "1/2", "--theta-f", "pi"], "sqrt_g0 must exceed 1"),
    (["--sqrt-g0", "4/3", "--theta-f", "pie"], "not a number"),
    (["--sqrt-g0", "4/3", "--theta-f", "pi", "--guess", "1,2"], "three numbers"),
])
def test_cli_shoot_bad_input(capsys, args, match):
    assert main(["shoot", *args]) == 2
    assert match in capsys.readouterr().err


def test_cli_paper_list_and_unknown(capsys, tmp_path):
    assert main(["paper", "--list"]) == 0
    listed = capsys.readouterr().out.split()
    assert all(name in listed for name in paper.FIGURES)
    assert main(["paper", "Fig9", "--out", str(tmp_path)]) == 2
    assert "unknown figure 'Fig9'" in capsys.readouterr().err
