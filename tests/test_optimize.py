"""aseleaf.optimize: ASE optimizers (LeafLBFGS, LBFGSB) with one force call per step."""

import numpy as np
import pytest
from ase.filters import FrechetCellFilter
from ase.io import read

import aseleaf
from aseleaf.checkpoint import optimizer_state, restore_optimizer_state
from aseleaf.optimize import LBFGSB, LeafLBFGS
from aseleaf.optimizers import OPTIMIZERS, make_optimizer


def _strip():
    return aseleaf.strip(24, 6, "1 - y/25", period=20.0, noise=0.02, seed=1)


@pytest.mark.parametrize("cls", [LeafLBFGS, LBFGSB])
def test_is_an_ase_optimizer_with_run_irun_attach_trajectory_logfile(tmp_path, cls):
    at = _strip()
    e0 = at.get_potential_energy()
    seen = []
    log, traj = tmp_path / "opt.log", tmp_path / "opt.traj"
    with cls(at, logfile=str(log), trajectory=str(traj)) as opt:
        opt.attach(lambda: seen.append(opt.nsteps), interval=5)
        assert opt.run(fmax=1e-12, steps=20) is False
        assert opt.nsteps == 20
        gen = opt.irun(fmax=1e-12, steps=3)
        assert [next(gen) for _ in range(4)] == [False] * 4 and opt.nsteps == 23
    assert seen[:5] == [0, 5, 10, 15, 20]
    assert len(read(traj, ":")) == 24
    lines = log.read_text().splitlines()
    assert cls.__name__ in lines[1] and len(lines) == 1 + 21 + 3
    assert at.get_potential_energy() < e0


@pytest.mark.parametrize("name", ["LeafLBFGS", "LBFGSB"])
def test_converges_to_a_buckled_minimum_in_fewer_steps_than_ase_lbfgs(name):
    # the landscape has many minima: from this start both land at E = 2.0504633,
    # ASE's LBFGS at 1.7186 (1,757 steps) and FIRE at 0.7928 (7,452 steps)
    assert name in OPTIMIZERS
    at = _strip()
    e0 = at.get_potential_energy()
    r = aseleaf.relax(at, fmax=1e-6, steps=1500, optimizer=name, progress=False,
                      handle_signals=False)
    assert r.converged and r.fmax < 1e-6 and r.energy < e0
    assert r.energy == pytest.approx(2.0504633, abs=1e-6) and r.steps < 1000
    assert np.abs(at.positions[:, 2]).max() > 2.5


def test_leaf_lbfgs_never_accepts_a_higher_energy():
    at = _strip()
    opt = make_optimizer("LeafLBFGS", at, len(at))
    accepted = []
    for _ in opt.irun(fmax=1e-8, steps=300):
        accepted.append(opt.f0)
    assert np.all(np.diff(accepted[1:]) <= 4e-16 * abs(accepted[1]))


@pytest.mark.slow  # ASE's FrechetCellFilter costs ~20 ms a call (logm, expm_frechet)
@pytest.mark.parametrize("cls", [LeafLBFGS, LBFGSB])
def test_free_period_through_frechet_cell_filter(cls):
    at = _strip()
    lam0 = at.cell[0, 0]
    filt = FrechetCellFilter(at, mask=[1, 0, 0, 0, 0, 0])
    with cls(filt, logfile=None) as opt:
        assert opt.run(fmax=1e-4, steps=3000)
    assert at.cell[0, 0] != pytest.approx(lam0, abs=1e-6)
    # the cell force is the virial / exp_cell_factor (= N by default)
    assert abs(at.get_stress()[0]) * at.get_volume() < 1e-4 * len(at)
    r = aseleaf.relax(_strip(), fmax=1e-4, steps=3000, optimizer=cls.__name__,
                      free_period=True, progress=False, handle_signals=False)
    assert r.converged and r.period == pytest.approx(at.cell[0, 0], abs=1e-3)


@pytest.mark.parametrize("cls", [LeafLBFGS, LBFGSB])
def test_state_round_trips_through_the_checkpoint_capture(cls):
    a, b = _strip(), _strip()
    oa = cls(a, logfile=None)
    oa.run(fmax=1e-12, steps=17)
    ob = cls(b, logfile=None)
    restore_optimizer_state(ob, optimizer_state(oa))
    b.positions = a.positions
    ob.nsteps = oa.nsteps
    oa.run(fmax=1e-12, steps=20)
    ob.run(fmax=1e-12, steps=20)
    np.testing.assert_array_equal(a.positions, b.positions)


