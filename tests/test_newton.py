"""LeafNewton (aseleaf.optimize.newton) and its sparse Cholesky (aseleaf.cholesky)."""

import numpy as np
import pytest
import scipy.sparse as sp

import aseleaf
from aseleaf.checkpoint import optimizer_state, restore_optimizer_state
from aseleaf.cholesky import BACKENDS, Cholesky, default_backend
from aseleaf.optimize import LeafLBFGS
from aseleaf.optimize.newton import LeafNewton, _steihaug
from aseleaf.optimize.registry import OPTIMIZERS


def _strip():
    return aseleaf.strip(24, 6, "1 - y/25", period=20.0, noise=0.02, seed=1)


def test_cholmod_is_the_default_back_end_here():
    """CI installs scikit-sparse (the [test] extra): the fast back end is the one tested."""
    assert default_backend() == "cholmod"


@pytest.mark.parametrize("backend", BACKENDS)
def test_factor_solves_and_tells_definite_from_indefinite(backend):
    rng = np.random.default_rng(0)
    a = sp.random(60, 60, density=0.1, random_state=1)
    a = (a + a.T).tocsr()
    w = np.linalg.eigvalsh(a.toarray())
    chol = Cholesky(backend)
    assert not chol.factor(a, beta=0.5 * w[0])            # still indefinite
    with pytest.raises(RuntimeError, match="no positive definite factor"):
        chol.solve(np.ones(60))
    beta = 1e-3 - w[0]                                     # just positive definite
    assert chol.factor(a, beta=beta)
    b = rng.standard_normal(60)
    x = chol.solve(b)
    np.testing.assert_allclose(a @ x + beta * x, b, atol=1e-8 * np.abs(x).max())
    assert chol.factor(a, beta=beta + 1.0) and chol.factorizations == 3


def test_cholmod_analyses_a_pattern_once():
    a = (sp.random(40, 40, density=0.2, random_state=2) + 10 * sp.identity(40)).tocsr()
    a = (a + a.T).tocsr()
    chol = Cholesky("cholmod")
    for beta in (0.0, 1.0, 2.0):
        assert chol.factor(a, beta)
    assert chol.analyses == 1
    b = (a + sp.random(40, 40, density=0.05, random_state=3) * 0.01).tocsr()
    assert chol.factor((b + b.T).tocsr()) and chol.analyses == 2


def test_unknown_back_end_is_refused():
    with pytest.raises(ValueError, match="backend must be one of cholmod, superlu, not 'mkl'"):
        Cholesky("mkl")


def test_registered_and_converges_to_a_tight_tolerance_in_few_newton_steps():
    """From the buckling strip LeafLBFGS needs 1,051 steps to fmax 1e-10; LeafNewton lands
    on the same minimum (E = 2.0504633, test_optimize) with a handful of Newton steps."""
    assert "LeafNewton" in OPTIMIZERS
    at = _strip()
    opt = LeafNewton(at, logfile=None)
    assert opt.run(fmax=1e-10, steps=2000)
    assert at.get_potential_energy() == pytest.approx(2.0504633, abs=1e-6)
    assert 0 < opt.newton_steps <= 10 and opt.nsteps < 600
    ref = _strip()
    slow = LeafLBFGS(ref, logfile=None)
    assert slow.run(fmax=1e-10, steps=3000) and slow.nsteps > 2 * opt.nsteps


@pytest.mark.parametrize("backend", BACKENDS)
def test_back_ends_reach_the_same_state(backend):
    at = _strip()
    opt = LeafNewton(at, logfile=None, solver=backend)
    assert opt.run(fmax=1e-10, steps=2000)
    assert at.get_potential_energy() == pytest.approx(2.050463259451, abs=1e-10)


def test_relax_uses_it_by_name_and_keeps_energy_going_down():
    at = _strip()
    r = aseleaf.relax(at, fmax=1e-9, steps=2000, optimizer="LeafNewton", progress=False,
                      handle_signals=False)
    assert r.converged and r.fmax < 1e-9 and r.optimizer == "LeafNewton"
    at = _strip()
    opt = LeafNewton(at, logfile=None)
    accepted = []
    for _ in opt.irun(fmax=1e-10, steps=2000):
        accepted.append(opt.f0)
    assert np.all(np.diff(accepted[1:]) <= 4e-16 * abs(accepted[1]))


@pytest.mark.parametrize("trust", [False, True])
def test_state_round_trips_through_the_checkpoint_capture_in_the_newton_phase(trust):
    a, b = _strip(), _strip()
    oa = LeafNewton(a, logfile=None, trust=trust)
    while oa.phase == 0:  # into the Newton phase
        oa.run(fmax=1e-12, steps=5)
    oa.run(fmax=1e-12, steps=1)
    ob = LeafNewton(b, logfile=None, trust=trust)
    restore_optimizer_state(ob, optimizer_state(oa))
    b.positions = a.positions
    ob.nsteps = oa.nsteps
    assert ob.phase == 1
    oa.run(fmax=1e-12, steps=6)
    ob.run(fmax=1e-12, steps=6)
    np.testing.assert_array_equal(a.positions, b.positions)


@pytest.mark.parametrize("trust", [False, True])
def test_resumed_relax_follows_the_uninterrupted_one_through_the_newton_phase(tmp_path,
                                                                              monkeypatch,
                                                                              trust):
    """Stopped two Newton steps in, resumed from the checkpoint: the factor is rebuilt from
    the saved point and the run ends where the uninterrupted one does, step for step."""
    monkeypatch.setitem(LeafNewton.defaults, "trust", trust)
    kw = dict(fmax=1e-10, optimizer="LeafNewton", progress=False, handle_signals=False)
    ref = _strip()
    opt = LeafNewton(ref, logfile=None)
    first_newton = next(opt.nsteps for _ in opt.irun(fmax=1e-10, steps=2000) if opt.phase)
    ref = _strip()
    r_ref = aseleaf.relax(ref, steps=2000, **kw)
    ck = tmp_path / "ck.npz"
    aseleaf.relax(_strip(), steps=first_newton + 2, checkpoint=ck, **kw)
    again = _strip()
    r = aseleaf.relax(again, steps=2000, checkpoint=ck, resume=True, **kw)
    assert r.converged and r.steps == r_ref.steps > first_newton + 2
    np.testing.assert_array_equal(again.positions, ref.positions)


def test_free_period_gets_the_newton_phase_through_frechet_cell_filter():
    """With λ free (FrechetCellFilter, mask xx) the Newton phase uses the filter's own
    Hessian (aseleaf.hessian.frechet_hessian): fmax 1e-10 with the stress gone."""
    from ase.filters import FrechetCellFilter

    at = aseleaf.strip(12, 4, "1 - y/25", period=10.0, noise=0.02, seed=1)
    opt = LeafNewton(FrechetCellFilter(at, mask=[1, 0, 0, 0, 0, 0]), logfile=None)
    assert opt.run(fmax=1e-10, steps=3000)
    assert opt.newton_steps > 0 and opt.nsteps < 400
    assert abs(at.get_stress()[0]) * at.get_volume() < 1e-8
    assert at.cell[0, 0] == pytest.approx(12.00208482, abs=1e-7)


def test_other_filters_run_as_leaf_lbfgs():
    from ase.filters import FrechetCellFilter

    at = _strip()
    opt = LeafNewton(FrechetCellFilter(at), logfile=None)  # the whole cell: no Hessian rows
    opt.run(fmax=1e-12, steps=30)
    assert opt.newton_steps == 0 and opt.factorizations == 0


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="need 0 < shift ≤ max_shift"):
        LeafNewton(_strip(), logfile=None, shift=1.0, max_shift=1e-3)


def _quadratic(eigenvalues, seed=0):
    """A random symmetric matrix with the given eigenvalues, a gradient and the SPD M."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((len(eigenvalues),) * 2))
    h = q @ np.diag(eigenvalues) @ q.T
    m = q @ np.diag(np.abs(eigenvalues) + 0.5) @ q.T  # a preconditioner unlike h
    return h, rng.standard_normal(len(eigenvalues)), m


def test_steihaug_interior_is_the_newton_step():
    """SPD and a radius larger than the Newton step: CG ends inside, at −h⁻¹g."""
    h, g, m = _quadratic(np.linspace(0.5, 4.0, 12))
    d, end, _ = _steihaug(h, g, lambda r: np.linalg.solve(m, r), 1e6, 1e-12, 50)
    assert end == "interior"
    np.testing.assert_allclose(d, -np.linalg.solve(h, g), rtol=1e-9)


@pytest.mark.parametrize("spectrum,end", [((0.5, 4.0), "boundary"), ((-1.0, 4.0), "curvature")])
def test_steihaug_stops_on_the_boundary_of_the_m_norm_ball(spectrum, end):
    """A small radius (SPD), or negative curvature met: |d|_M = δ exactly and the model
    falls (gᵀd + ½dᵀhd < 0)."""
    h, g, m = _quadratic(np.linspace(*spectrum, 12), seed=2)
    delta = 0.05 if end == "boundary" else 1e3
    d, got, _ = _steihaug(h, g, lambda r: np.linalg.solve(m, r), delta, 1e-12, 50)
    assert got == end
    assert np.sqrt(d @ m @ d) == pytest.approx(delta, rel=1e-10)
    assert g @ d + 0.5 * d @ h @ d < 0


def test_trust_region_takes_trials_by_the_models_fit_and_converges():
    """trust=True: a rejected trial shrinks Δ fourfold and is tried again from x₀; the
    strip converges to fmax 1e-10 with one factorisation per few Newton steps. The
    first trust-region trial is rejected by hand (a CPU's rounding decides whether a
    real one is), so that the Δ/4 rule is always exercised."""

    class RejectFirst(LeafNewton):
        def _acceptable(self, f):
            ok = super()._acceptable(f)
            if self.phase == 1 and not self.forced:
                self.forced, self.rho = True, 0.0
                return False
            return ok

    at = _strip()
    opt = RejectFirst(at, logfile=None, trust=True, cg_maxiter=30)
    opt.forced = False
    seen = []
    for _ in opt.irun(fmax=1e-10, steps=3000):
        if opt.phase == 1:
            seen.append((opt.nls, opt.delta))
    assert opt.forced and opt.newton_steps > 0 and opt.factorizations < opt.newton_steps
    assert np.sqrt((at.get_forces() ** 2).sum(1).max()) < 1e-10
    rejected = [(a, b) for a, b in zip(seen, seen[1:], strict=False) if b[0] == a[0] + 1]
    assert rejected
    for (_, delta0), (_, delta1) in rejected:
        assert delta1 == pytest.approx(delta0 / 4)


def test_newton_phase_with_self_contact():
    """The folded strip of tests/test_hessian.py with contact on: LeafNewton's Newton
    phase (the contact pairs' blocks in the Hessian) converges to fmax 1e-9."""
    from test_hessian import _sheet  # tests/ is on pytest's path (rootdir, no __init__)

    at = _sheet("contact")
    opt = LeafNewton(at, logfile=None)
    assert opt.run(fmax=1e-9, steps=3000)
    assert opt.newton_steps > 0 and at.calc.contact_term is not None
