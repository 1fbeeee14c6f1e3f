"""aseleaf.optimize: ASE optimizers (LeafLBFGS, LBFGSB) with one force call per step."""

import numpy as np
import pytest
from ase.filters import FrechetCellFilter
from ase.io import read

import aseleaf
from aseleaf.checkpoint import optimizer_state, restore_optimizer_state
from aseleaf.optimize import LBFGSB, LeafLBFGS
from aseleaf.optimize.registry import OPTIMIZERS, make_optimizer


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


#: E after ten steps from _strip() by step(gradient), the contract before issue 23 (aseleaf
#: 3e0fd85^): step(f) with the forces must take the very same steps
_TEN_STEPS = {"LeafLBFGS": 14.420882639882555, "LBFGSB": 15.286919249937544,
              "LeafNewton": 14.420882639882555}


@pytest.mark.parametrize("name", list(_TEN_STEPS))
def test_step_takes_the_forces_as_ase_s_step_does(name):
    """step(f) with f = F, (N, 3) or flat, moves downhill exactly as step() (what ASE's
    loop calls: the optimizable's forces) and as step(gradient) did before."""
    cls = OPTIMIZERS[name].load()
    ends = []
    for how in ("forces", "flat forces", "none"):
        at = _strip()
        e0 = at.get_potential_energy()
        opt = cls(at, logfile=None)
        energies = [e0]
        for _ in range(10):
            f = at.get_forces()
            opt.step({"forces": f, "flat forces": f.reshape(-1), "none": None}[how])
            energies.append(at.get_potential_energy())
        assert energies[-1] < e0 and min(energies) == energies[-1]
        assert energies[-1] == pytest.approx(_TEN_STEPS[name], rel=1e-12)
        ends.append(at.positions.copy())
    np.testing.assert_array_equal(ends[0], ends[1])
    np.testing.assert_array_equal(ends[0], ends[2])


def _count_calls(at) -> dict:
    """Count the calculator's calculations and its get_property calls (each a state check)."""
    counts = {"calculate": 0, "get_property": 0}
    for name in counts:
        inner = getattr(at.calc, name)

        def counted(*args, _inner=inner, _name=name, **kwargs):
            counts[_name] += 1
            return _inner(*args, **kwargs)

        setattr(at.calc, name, counted)
    return counts


@pytest.mark.parametrize("name", ["LeafLBFGS", "LBFGSB", "LeafNewton"])
def test_one_calculator_call_per_step_in_ase_s_loop(tmp_path, name):
    """ASE's loop asks for the gradient three times a step and the energy twice (ASE's
    LBFGS: four state checks a step here); ours ask the calculator once, a log file
    written or not, LeafNewton's Newton phase included."""
    for logfile in (None, str(tmp_path / "opt.log")):
        at = _strip()
        counts = _count_calls(at)
        opt = OPTIMIZERS[name].load()(at, logfile=logfile)
        per_step = []
        for _ in opt.irun(fmax=1e-8, steps=600):
            per_step.append(dict(counts))
            counts.update(calculate=0, get_property=0)
        assert per_step[0] == {"calculate": 1, "get_property": 1}  # the start
        assert all(c == {"calculate": 1, "get_property": 1} for c in per_step[1:])
        assert len(per_step) == opt.nsteps + 1 > 100
    if name == "LeafNewton":
        assert opt.newton_steps > 0


def test_log_and_trajectory_are_written_as_ase_writes_them(tmp_path):
    """ASE's header and lines (E and fmax of each step, step 0 the start); one frame a step,
    and a second optimizer appending to the trajectory does not repeat its start."""
    log, traj = tmp_path / "opt.log", tmp_path / "opt.traj"
    at = _strip()
    with LeafLBFGS(at, logfile=str(log), trajectory=str(traj)) as opt:
        opt.run(fmax=1e-12, steps=8)
    with LBFGSB(at, logfile=str(log), trajectory=str(traj), append_trajectory=True) as opt:
        opt.run(fmax=1e-12, steps=5)
    frames = read(traj, ":")
    assert len(frames) == 9 + 5
    lines = log.read_text().splitlines()
    header = f"{' ' * len('LeafLBFGS')}  {'Step':>4} {'Time':>8} {'Energy':>15}  {'fmax':>12}"
    assert lines[0] == header and lines[10].startswith(" " * len("LBFGSB") + "  Step")
    rows = [line.split() for line in lines[1:10] + lines[11:]]
    assert [(r[0], int(r[1])) for r in rows] == (
        [("LeafLBFGS:", k) for k in range(9)] + [("LBFGSB:", k) for k in range(6)])
    logged = [(float(r[3]), float(r[4])) for r in rows[:9] + rows[10:]]  # LBFGSB's 0 = frame 8
    for (e, fmax), frame in zip(logged, frames, strict=True):
        assert e == pytest.approx(frame.get_potential_energy(), abs=1e-6)
        assert fmax == pytest.approx(np.linalg.norm(frame.get_forces(), axis=1).max(), abs=1e-6)
    assert logged[0][0] > logged[8][0] > logged[-1][0]


def test_atoms_moved_between_runs_are_seen():
    """The kept gradient belongs to one point: run and irun ask again where the atoms are."""
    at = _strip()
    opt = LeafLBFGS(at, logfile=None)
    opt.run(fmax=1e-12, steps=5)
    at.rattle(0.05, seed=2)
    f = at.get_forces().copy()
    assert opt.run(fmax=1e9, steps=5)  # converged at the start, at the moved point
    np.testing.assert_array_equal(opt.optimizable.get_gradient(), -f.reshape(-1))
    at.rattle(0.05, seed=3)
    f = at.get_forces().copy()
    next(opt.irun(fmax=1e9))
    np.testing.assert_array_equal(opt.optimizable.get_gradient(), -f.reshape(-1))
    assert opt.optimizable.get_value() == at.get_potential_energy()


def test_no_private_name_of_ase_s_optimizer_is_used():
    """The optimizers run in ASE's public Optimizer contract (issue 23)."""
    from pathlib import Path

    import aseleaf.optimize as package

    private = ("_traj_is_empty", "_use_force_consistent_energy", "_logfile", "_get_gradient",
               "_opentraj")
    for path in Path(package.__file__).parent.glob("*.py"):
        text = path.read_text()
        assert not [p for p in private if p in text], path.name


def test_lbfgsb_refuses_a_setulb_of_another_signature(monkeypatch):
    from scipy.optimize import _lbfgsb

    def setulb(*args):
        """setulb(m,x,l,u,nbd,f,g,factr,pgtol,wa,iwa,task,iprint,csave,lsave,isave,dsave)"""

    monkeypatch.setattr(_lbfgsb, "setulb", setulb)
    with pytest.raises(ImportError, match="SciPy .* has setulb.m,x,l,u,nbd,f,g,factr,pgtol,"
                                          "wa,iwa,task,iprint"):
        LBFGSB(_strip(), logfile=None)


def _two_loop_reference(g, pairs):
    """−H g by the textbook two-loop recursion (Nocedal & Wright, Alg. 7.4), H₀ = γ I."""
    q, alphas = g.copy(), []
    for s, y in reversed(pairs):
        a = (s @ q) / (s @ y)
        alphas.append(a)
        q -= a * y
    s, y = pairs[-1]
    r = (s @ y) / (y @ y) * q
    for (s, y), a in zip(pairs, reversed(alphas), strict=True):
        r += (a - (y @ r) / (s @ y)) * s
    return -r


@pytest.mark.parametrize("k, m, head", [(1, 4, 1), (3, 4, 0), (4, 4, 2), (10, 10, 7)])
def test_compact_direction_is_the_two_loop_direction(k, m, head):
    from aseleaf.optimize.lbfgs import _combine, _history_dots, compact_weights

    rng = np.random.default_rng(k)
    n = 3 * 517  # not a multiple of the block: the last block is partial
    a_nn = rng.standard_normal((n, n)) / np.sqrt(n)
    a_nn = a_nn @ a_nn.T + 0.1 * np.eye(n)           # SPD: every pair has s·y > 0
    s_mn, y_mn = np.zeros((m, n)), np.zeros((m, n))
    slots = (head - k + np.arange(k)) % m             # a ring, oldest to newest
    for c in slots:
        s_mn[c] = rng.standard_normal(n)
        y_mn[c] = a_nn @ s_mn[c]
    g = rng.standard_normal(n)
    dots = np.zeros((4, k))
    _history_dots(g, s_mn, y_mn, slots, slots[-1], *dots)
    np.testing.assert_allclose(dots[0], s_mn[slots] @ g, rtol=1e-12)
    np.testing.assert_allclose(dots[3], y_mn[slots] @ y_mn[slots[-1]], rtol=1e-12)
    sy = s_mn[slots] @ y_mn[slots].T
    yy = y_mn[slots] @ y_mn[slots].T
    ws, wy, gamma = compact_weights(sy, yy, dots[0], dots[1])
    x0, d, x = rng.standard_normal(n), np.zeros(n), np.zeros(n)
    dg, big = _combine(g, s_mn, y_mn, slots, ws, wy, gamma, x0, d, x)
    ref = _two_loop_reference(g, [(s_mn[c], y_mn[c]) for c in slots])
    np.testing.assert_allclose(d, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(x, x0 + ref, rtol=1e-9, atol=1e-12)
    assert dg == pytest.approx(ref @ g, rel=1e-9) and dg < 0
    assert big == pytest.approx((ref.reshape(-1, 3) ** 2).sum(axis=1).max(), rel=1e-9)


@pytest.mark.parametrize("history", ["float32", "float64"])
def test_history_precision_reaches_the_same_minimum(history):
    at = _strip()
    opt = LeafLBFGS(at, logfile=None, history=history)
    assert opt.s.dtype == np.dtype(history)
    assert opt.run(fmax=1e-6, steps=1500)
    assert at.get_potential_energy() == pytest.approx(2.0504633, abs=1e-6)


def test_bad_history_dtype_is_refused():
    with pytest.raises(ValueError, match="history must be 'float32' or 'float64', not 'float16'"):
        LeafLBFGS(_strip(), logfile=None, history="float16")


def test_the_old_registry_name_still_imports_with_a_deprecation_warning(moved_module_warns):
    """aseleaf.optimizers moved to aseleaf.optimize.registry: for one release the old name
    gives the same objects and one DeprecationWarning."""
    assert moved_module_warns("aseleaf.optimizers", "aseleaf.optimize.registry",
                              "aseleaf.optimize.registry") == 1


def test_the_registry_imports_without_numba():
    """aseleaf.optimize loads its classes on first use, so the registry (read by config
    checks) costs no Numba import."""
    import subprocess
    import sys

    code = ("import sys, aseleaf.optimize.registry as r; assert 'LeafLBFGS' in r.OPTIMIZERS; "
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.split() == ["False"]
