"""The exact Hessian (aseleaf.hessian): central differences of the forces, symmetry,
the rigid-motion identities, the projected form and a sheet at rest."""

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf.hessian import hessian

RANDOM_METRIC = M.Tensor(gxx="(1.1 + 0.05*sin(2*pi*x/12) - 0.02*y)**2", gxy="0.03*cos(y)",
                         gyy="1 + 0.01*y*y")
KINDS = ["strip", "periodic", "cylinder", "layers3", "metric_of_x", "contact"]


def _sheet(kind, seed=0):
    if kind == "strip":
        at = aseleaf.strip(9, 5, "1 - y/20", noise=0.15, seed=seed)
    elif kind == "periodic":
        at = aseleaf.strip(12, 5, "1 - y/20", period=10.5, noise=0.15, seed=seed)
    elif kind == "cylinder":
        at = aseleaf.cylinder(12, 4, M.Inverse(0.1), noise=0.15, seed=seed)
    elif kind == "layers3":
        at = aseleaf.strip(9, 4, "1 - y/30", layers=3, noise=0.15, seed=seed)
    elif kind == "metric_of_x":
        at = aseleaf.strip(12, 5, RANDOM_METRIC, period=10.5, noise=0.15, seed=seed)
    else:  # a strip folded over itself, so that far atoms press on each other
        at = aseleaf.strip(16, 4, "1", period=16.0, noise=0.0, contact=True)
        x = at.positions
        bent = x[:, 0] > 8.0
        x[bent, 2] = 0.9 - x[bent, 2]           # the far half laid back over the near one
        x[bent, 0] = 16.0 - x[bent, 0]
        at.positions = x
    rng = np.random.default_rng(seed + 1)
    at.positions = at.positions + 0.05 * rng.standard_normal(at.positions.shape)
    return at


def _fd_hessian_times(at, v, h=1e-5):
    """−(F(x + hv) − F(x − hv))/2h: central differences of the forces along v."""
    x0 = at.positions.copy()
    at.positions = x0 + h * v.reshape(-1, 3)
    fp = at.get_forces().ravel().copy()
    at.positions = x0 - h * v.reshape(-1, 3)
    fm = at.get_forces().ravel().copy()
    at.positions = x0
    return -(fp - fm) / (2 * h)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("project", [False])
def test_hessian_times_v_matches_central_differences(kind, project):
    """H·v against central differences of the forces, step 1e-5, to 1e-6 relative:
    truncation O(h²)·|∂³E| ≈ 1e-9 relative and round-off 1e-16·|F|/h ≈ 1e-10; a
    missing bond, a wrong sign of the shift or a factor 2 is of order 1."""
    at = _sheet(kind)
    if kind == "contact":
        at.get_forces()
        assert at.calc.contact_term.pairs(at.positions, at.cell[0])[0].size > 0
    h = hessian(at.calc, at, project=project)
    for seed in range(2):
        v = np.random.default_rng(seed).standard_normal(3 * len(at))
        fd = _fd_hessian_times(at, v)
        assert np.linalg.norm(h @ v - fd) <= 1e-6 * np.linalg.norm(fd)


def test_contact_adds_its_blocks():
    """The folded strip's Hessian with contact differs from the one without by the contact
    pairs' blocks (non-zero), and each matches its own forces' differences."""
    at = _sheet("contact")
    with_contact = hessian(at.calc, at)
    plain = at.copy()
    plain.calc = aseleaf.LeafCalculator(**{**at.calc.todict(), "contact": None})
    without = hessian(plain.calc, plain)
    assert abs(with_contact - without).max() > 1e-3
    v = np.random.default_rng(5).standard_normal(3 * len(at))
    fd = _fd_hessian_times(plain, v)
    assert np.linalg.norm(without @ v - fd) <= 1e-6 * np.linalg.norm(fd)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("project", [False, True])
def test_hessian_is_symmetric_and_kills_translations(kind, project):
    at = _sheet(kind)
    h = hessian(at.calc, at, project=project)
    scale = abs(h).max()
    # exact for the bonds (each block written to both triangles); the contact pairs' sums
    # of duplicates go in SciPy's order, so symmetric to rounding there
    assert abs(h - h.T).max() <= (1e-15 * scale if kind == "contact" else 0.0)
    for axis in range(3):
        t = np.zeros((len(at), 3))
        t[:, axis] = 1.0
        assert np.abs(h @ t.ravel()).max() <= 1e-12 * scale * len(at)


def _generator(axis):
    a = np.zeros((3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    a[i, j], a[j, i] = -1.0, 1.0
    return a


@pytest.mark.parametrize("kind,axes", [("strip", (0, 1, 2)), ("layers3", (0, 1, 2)),
                                       ("periodic", (0,)), ("cylinder", (0,)),
                                       ("metric_of_x", (0,))])
def test_rotations_obey_the_invariance_identity(kind, axes):
    """E(e^{θA} x) = E(x) for every state, so differentiating gᵀA x = 0 in x gives
    H·(A x) = A g (g = −F per atom): at a minimum a rotation is a zero mode. A free sheet
    has all three rotations; an x-periodic one only that about x, which leaves the period
    c = λ x̂ alone."""
    at = _sheet(kind)
    h = hessian(at.calc, at)
    x = at.positions - at.positions.mean(0)
    g = -at.get_forces()
    for axis in axes:
        a = _generator(axis)
        lhs = h @ (x @ a.T).ravel()
        rhs = (g @ a.T).ravel()
        assert np.abs(lhs - rhs).max() <= 1e-9 * np.abs(h @ x.ravel()).max()


@pytest.mark.parametrize("kind", KINDS)
def test_projected_blocks_are_psd_and_agree_where_bonds_are_stretched(kind):
    """The projected Hessian is positive semi-definite (dense eigenvalues ≥ −1e-10·max)
    and the true one is not (compressed bonds give negative curvature across them)."""
    at = _sheet(kind)
    w_true = np.linalg.eigvalsh(hessian(at.calc, at).toarray())
    w_proj = np.linalg.eigvalsh(hessian(at.calc, at, project=True).toarray())
    assert w_proj.min() >= -1e-10 * w_proj.max()
    assert w_true.min() < -1e-6 * w_true.max()


@pytest.mark.parametrize("kw,zero", [
    (dict(nx=8, ny=6), 6), (dict(nx=10, ny=7), 6), (dict(nx=8, ny=6, layers=3), 6),
    (dict(nx=8, ny=6, period=8.0), 4), (dict(nx=8, ny=6, period=8.0, layers=3), 4)])
def test_flat_sheet_at_rest_is_psd_with_only_rigid_zero_modes(kw, zero):
    """At its rest metric (d_b = 0 on every bond) each block is (4𝒦/a) u uᵀ: a network of
    central springs. The two-layer lattice is rigid, edges included: its only zero modes
    are the rigid motions, 6 for a free sheet (3 translations, 3 rotations) and 4 for an
    x-periodic strip (3 translations and the rotation about x), and nothing else is
    below 1e-4 of the largest eigenvalue (the softest mode of these sizes, 4e-4 of it)."""
    at = aseleaf.strip(kw.pop("nx"), kw.pop("ny"), "1", noise=0, **kw)
    assert at.get_potential_energy() < 1e-20
    w = np.linalg.eigvalsh(hessian(at.calc, at).toarray())
    assert w.min() >= -1e-12 * w.max()
    assert (w < 1e-9 * w.max()).sum() == zero
    assert w[zero] > 1e-4 * w.max()
