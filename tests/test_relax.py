"""relax(): optimizers, fixed and free period, starts, trajectories; Fig. strip_comparison."""

import math

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf.errors import InputError


@pytest.mark.parametrize("optimizer", [
    pytest.param("FIRE", marks=pytest.mark.slow),
    pytest.param("FIRE2", marks=pytest.mark.slow),
    "LBFGS",
    pytest.param("BFGS", marks=pytest.mark.slow),
])
def test_uniform_metric_with_free_period_relaxes_to_c_times_L(optimizer):
    """g = c²·I: the flat sheet scaled by c is a zero-energy state, period c·L."""
    c, nx = 1.08, 10
    at = aseleaf.strip(nx, 4, M.Tensor(gxx=f"{c * c}", gyy=f"{c * c}"), period=float(nx),
                       noise=0)
    r = aseleaf.relax(at, fmax=1e-7, steps=5000, optimizer=optimizer, free_period=True,
                      progress=False)
    assert r.converged
    assert r.period == pytest.approx(c * nx, rel=1e-6)
    assert r.energy == pytest.approx(0.0, abs=1e-12)


@pytest.mark.slow
def test_precon_lbfgs_relaxes_a_small_strip():
    at = aseleaf.strip(16, 4, "1 - y/30", period=15.0, noise=0.01)
    e0 = at.get_potential_energy()
    r = aseleaf.relax(at, fmax=1e-3, steps=3000, optimizer="PreconLBFGS", progress=False)
    assert r.converged and r.energy < e0 and r.fmax < 1e-3


def test_relax_writes_a_trajectory_that_load_rebuilds(tmp_path):
    at = aseleaf.strip(16, 4, "1 - y/30", period=15.0, noise=0.01)
    traj = tmp_path / "leaf.traj"
    r = aseleaf.relax(at, fmax=1e-3, steps=57, trajectory=traj, traj_interval=10, progress=False)
    from ase.io import read

    frames = read(traj, ":")
    assert len(frames) == 1 + r.steps // 10 + (r.steps % 10 != 0)
    back = aseleaf.load(traj)
    assert isinstance(back.calc, aseleaf.LeafCalculator)
    assert back.get_potential_energy() == pytest.approx(r.energy, rel=1e-12)
    np.testing.assert_allclose(back.get_forces(), at.get_forces(), atol=1e-12)
    assert back.calc.todict() == at.calc.todict()


def test_initial_flat_is_seeded_and_restartable_from_atoms():
    at = aseleaf.strip(12, 4, "1 - y/30", period=11.0)
    from aseleaf.relax import initial_positions

    a, _, _ = initial_positions(at, "flat", seed=5, noise=0.01)
    b, _, _ = initial_positions(at, "flat", seed=5, noise=0.01)
    c, _, _ = initial_positions(at, "flat", seed=6, noise=0.01)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.ptp(a[:, 0]) < 11.0  # compressed into the period
    other = at.copy()
    other.positions += 0.1
    g, _, label = initial_positions(at, other)
    assert label == "given" and np.allclose(g, other.positions)


def test_bfgs_is_refused_on_large_sheets():
    at = aseleaf.strip(100, 16, "1", period=100.0)
    with pytest.raises(InputError, match="BFGS stores a dense 9600×9600 Hessian"):
        aseleaf.relax(at, optimizer="BFGS", steps=1, progress=False)


@pytest.mark.parametrize("kwargs, match", [
    ({"optimizer": "SGD"}, "unknown optimizer 'SGD'; valid optimizers are FIRE"),
    ({"fmax": -1}, "fmax must be a positive number"),
    ({"steps": 1.5}, "steps must be a non-negative integer"),
    ({"initial": "spiral"}, "initial must be one of current, flat, analytic"),
    ({"initial": "missing.traj"}, "no such trajectory file"),
])
def test_bad_relax_arguments(kwargs, match):
    at = aseleaf.strip(8, 3, "1", period=8.0)
    with pytest.raises(InputError, match=match):
        aseleaf.relax(at, progress=False, **kwargs)


def test_free_period_needs_a_periodic_strip():
    at = aseleaf.strip(8, 3, "1")
    with pytest.raises(InputError, match="free_period needs an x-periodic strip"):
        aseleaf.relax(at, free_period=True, progress=False)


@pytest.mark.slow
def test_strip_comparison_direct_minimisation_from_the_analytic_shape():
    """Fig. `strip_comparison`: L = 200, 12 rows, 2 layers, √g_xx = 1 − y/R, R = 200/π, λ = 150.

    The paper quotes 1.377 𝒦a³ for its direct minimisation. From the analytic
    shape of Eq. `vectors`, FIRE reaches fmax 1e-4 at E = 1.3054 𝒦a³ in about
    2,500 steps (measured), below the paper's number and below the analytic
    continuum estimate 1.3571: the paper's run stopped early.
    """
    at = aseleaf.strip(200, 12, M.Linear(1.0, 200 / math.pi), period=150.0)
    r = aseleaf.relax(at, fmax=1e-4, steps=6000, optimizer="FIRE", initial="analytic",
                      progress=False)
    assert r.converged
    assert r.energy == pytest.approx(1.3054, abs=2e-3)
    assert r.energy < 1.3557 < 1.377


def test_relax_from_the_taper_start_of_a_cylinder():
    """initial="taper" rebuilds the tapered start; below the bound it is nearly relaxed."""
    from aseleaf.metric import Inverse

    at = aseleaf.cylinder(60, 8, Inverse(0.5 * 2 * math.pi / 60), noise=0)
    e_cylinder = at.get_potential_energy()
    r = aseleaf.relax(at, fmax=1e-3, steps=3000, initial="taper", progress=False)
    assert r.initial == "taper" and r.converged
    taper = aseleaf.cylinder(60, 8, Inverse(0.5 * 2 * math.pi / 60), noise=0, start="taper")
    assert taper.get_potential_energy() < 0.05 * e_cylinder
    assert r.energy <= taper.get_potential_energy()


def test_progress_lines_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    """Off a terminal, relax() prints a line every PROGRESS_SECONDS (here: every chance)."""
    monkeypatch.setattr("aseleaf.run.PROGRESS_SECONDS", 0.0)
    at = aseleaf.strip(12, 4, "1 - y/30", period=11.0)
    aseleaf.relax(at, steps=30, initial="flat")
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("relax: step")]
    assert len(lines) >= 2 and all("fmax" in ln and "steps/s" in ln for ln in lines)
    assert all("(target 0.0001, " in ln and "% of the way on a log scale" in ln for ln in lines)
    aseleaf.relax(at, steps=30, initial="flat", progress=False)
    assert "relax: step" not in capsys.readouterr().err


def test_the_progress_bar_shows_fmax_approaching_its_target_on_a_log_scale(capsys):
    from aseleaf.run import _Progress

    p = _Progress(1000, 0, True)
    p.target = 1e-4
    p.tick(0, 5.0, 1e-1)  # the first fmax: 0 %
    assert p.bar.n == 0
    p.tick(1, 4.0, 1e-2)  # one decade of three: a third
    assert p.bar.n == 333
    p.tick(2, 3.9, 1e-1)  # fmax up again: the bar holds the best so far
    assert p.bar.n == 333
    p.tick(3, 3.0, 1e-3)
    assert p.bar.n == 667
    p.tick(4, 2.0, 0.9e-4)
    assert p.bar.n == 1000
    assert p.bar.desc.startswith("fmax 9.00e-05  E 2  step 4/1000")
    p.close()
    assert "relax fmax 1.0e-01 → 0.0001 (log scale)" in capsys.readouterr().err


def test_relax_optimizers_name_is_deprecated_for_optimizer_names():
    """aseleaf.relax.OPTIMIZERS (a tuple, unlike aseleaf.optimize.registry.OPTIMIZERS, a dict) still
    works for one release, with a DeprecationWarning; OPTIMIZER_NAMES is its new name."""
    import sys

    from aseleaf.optimize import registry as optimizers

    module = sys.modules["aseleaf.relax"]
    with pytest.warns(DeprecationWarning, match="OPTIMIZER_NAMES"):
        old = module.OPTIMIZERS
    assert old == module.OPTIMIZER_NAMES == tuple(optimizers.OPTIMIZERS)
