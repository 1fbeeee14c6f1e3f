"""Every figure of the paper (aseleaf.paper.make) has a quick version: pictures and numbers."""

import json
import os

import numpy as np
import pytest

import aseleaf
from aseleaf import paper


def test_every_figure_is_registered_with_a_make_function():
    import importlib

    for name, (module, _) in paper.FIGURES.items():
        assert callable(importlib.import_module(f"aseleaf.figures.{module}").make), name


@pytest.mark.slow
def test_trumpet_quick(tmp_path):
    """Fig. `trumpet` quick: (a) at the bound stays axisymmetric, (b) above it ripples."""
    s = paper.make("trumpet", tmp_path, quick=True)
    pngs = [f for f in s["files"] if str(f).endswith(".png")]
    assert len(pngs) >= 2 and all(os.path.getsize(f) > 1000 for f in pngs)
    assert s["a"]["ripples"] == 0 and s["b"]["ripples"] > 0
    assert s["a"]["bound"] == pytest.approx(1.0)
    assert s["headline"].startswith("(a) bound 1: 0 ripples")
    for n in ("a", "b"):  # stamped unless the quick panel met the full figure's fmax 1e-3
        assert (s[n]["quick_note"] != "") == (not s[n]["converged"] or s[n]["fmax"] > 1e-3)
        deep = s[n]["deep"]  # LeafNewton's deep stage ends at a minimum
        assert deep["converged"] and deep["fmax"] < 1e-8 and deep["lambda_min"] > -2e-6


def test_example_script_runs(tmp_path, capsys):
    """``python examples/edge.py --out DIR --quick``: the summary, as JSON, of the files written."""
    assert paper.script("edge", ["--out", str(tmp_path), "--quick"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["figure"] == "edge"
    assert sorted(summary["files"]) == sorted(str(f) for f in tmp_path.iterdir())
    assert all(os.path.getsize(f) > 1000 for f in summary["files"])


@pytest.mark.slow
def test_paper_edge_quick(tmp_path, is_picture):
    summary = paper.make("edge", tmp_path, quick=True)
    assert is_picture(tmp_path / "edge.png")
    assert (tmp_path / "edge.pdf").stat().st_size > 1000
    assert {str(tmp_path / "edge.png"), str(tmp_path / "edge.pdf")} <= set(summary["files"])
    rows = summary["curves"]
    assert [r["sqrt_g0"] for r in rows] == pytest.approx([1.2, 4 / 3, 2, 3, 4, 5.6])
    # fixed λ: every curve spans three wavelengths; the waves grow taller with √g0
    assert all(r["lx_end"] == pytest.approx(3.0) for r in rows)
    assert np.all(np.diff([r["ly_max"] - r["ly_min"] for r in rows]) > 0)
    assert summary["self_contact_sqrt_g0"] == pytest.approx(5.6033, abs=1e-3)


@pytest.mark.slow
def test_paper_membrane_setup_quick(tmp_path, is_picture):
    summary = paper.make("Membrane_setup", tmp_path, quick=True)
    for name in ("Membrane_setup.png", "Membrane_setup.pdf"):
        assert (tmp_path / name).stat().st_size > 5_000
    assert is_picture(tmp_path / "Membrane_setup.png")
    assert set(map(str, summary["files"])) >= {str(tmp_path / "Membrane_setup.png")}
    assert summary["steps"] > 0 and np.isfinite(summary["energy"])
    assert summary["edge_to_bulk"] == pytest.approx(summary["sqrt_gxx_edge"]
                                                    / summary["sqrt_gxx_far"])
    # two generations: the slow term's wave spans the sheet, the fast term's hugs the edge
    m_fast, m_slow = summary["wave_numbers"]
    at = aseleaf.load(tmp_path / "Membrane_setup.traj")
    nx, ny = summary["nx"], summary["ny"]
    z_ji = at.positions[:, 2].reshape(2, ny, nx).mean(axis=0)
    amp_jm = np.abs(np.fft.rfft(z_ji - z_ji.mean(axis=1, keepdims=True), axis=1)) * 2 / nx
    edge, mid = amp_jm[0], amp_jm[ny // 2]
    assert edge[m_fast] > 1.0 and edge[m_fast] > 5 * mid[m_fast]
    assert mid[m_slow] > 1.0 and mid[m_slow] > 0.5 * edge[m_slow]


@pytest.mark.slow
def test_paper_strip_comparison_quick(tmp_path):
    s = paper.make("strip_comparison", tmp_path, quick=True)
    assert all(os.path.getsize(f) > 1000 for f in s["files"])
    assert s["analytic_dominant"] > s["euler_lagrange_dominant"]
    assert s["direct"]["energy"] < s["lattice_energy_of_analytic_shape"]
    # the energies side by side; a quick run that stopped early says so
    assert s["headline"].startswith("analytic 1.357071, Euler–Lagrange 1.355686, direct ")
    assert s["headline"].endswith("(quick: fmax {:.1e}, not converged)".format(s["direct"]["fmax"]))


@pytest.mark.slow
def test_paper_strip_comparison2_finds_the_1_2075_solution(tmp_path):
    """1.2075 is E·200/L on the 2:3 branch, not a total energy.

    docs/paper_notes.md, "1.2075 is an energy per length".
    """
    s = paper.make("strip_comparison2", tmp_path, quick=True)
    assert s["theta_f_of_paper_value_over_pi"] == pytest.approx(1.1305, abs=1e-3)
    sol = s["solution_at_paper_value"]
    assert sol["energy_200_over_L"] == pytest.approx(1.2075, abs=1e-9)
    assert sol["sqrt_g0"] == pytest.approx(4 / 3, abs=1e-8)
    e = [b["E_200_over_L"] for b in s["branch"]]
    assert all(b < a for a, b in zip(e, e[1:], strict=False))  # falls along the branch
    assert all(os.path.getsize(f) > 1000 for f in s["files"])


@pytest.mark.slow
def test_composite_strip_quick_long_wave_is_lower(tmp_path):
    """3λ, 3L (Fig. `composite_strip`): one long Eq. VAR4 wave beats three short waves."""
    s = paper.make("composite_strip", tmp_path, quick=True)
    long, short = s["runs"]["one long Euler-Lagrange wave"], s["runs"]["three short waves"]
    assert long["energy"] < 0.7 * short["energy"]
    assert s["euler_lagrange_long_wave"]["theta_f_over_pi"] == pytest.approx(3.0)
    assert s["lowest"] == "one long Euler-Lagrange wave"
