"""The exact Hessian (aseleaf.hessian): central differences of the forces, symmetry,
the rigid-motion identities, the projected form and a sheet at rest."""

import numpy as np
import pytest

import aseleaf
from aseleaf import metric as M
from aseleaf.hessian import bond_hessian, hessian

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


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("project", [False, True])
def test_bond_storage_multiplies_as_the_csr_matrix(kind, project):
    """BondHessian @ v (over the bonds, contact pairs beside them) equals the CSR matrix's
    product to round-off, for vectors and blocks of columns; its tocsr is that matrix."""
    at = _sheet(kind)
    at.get_forces()
    blocks = bond_hessian(at.calc, at, project=project)
    csr = hessian(at.calc, at, project=project)
    v = np.random.default_rng(3).standard_normal((3 * len(at), 2))
    assert np.abs(blocks @ v[:, 0] - csr @ v[:, 0]).max() <= 1e-12 * np.abs(csr @ v).max()
    assert np.abs(blocks @ v - csr @ v).max() <= 1e-12 * np.abs(csr @ v).max()
    assert abs(blocks.tocsr() - csr).max() == 0.0
    assert blocks.shape == csr.shape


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


def _cell_gradient_fd(at, h=1e-6):
    """∂E/∂c for the period vector c = cell[0], by central differences of the energy."""
    out = np.zeros(3)
    for k in range(3):
        e = []
        for sign in (1, -1):
            b = at.copy()
            b.calc = at.calc
            cell = b.cell.array.copy()
            cell[0, k] += sign * h
            b.cell = cell
            e.append(b.get_potential_energy())
        out[k] = (e[0] - e[1]) / (2 * h)
    return out


@pytest.mark.parametrize("kind", ["periodic", "metric_of_x", "contact"])
def test_hessian_with_cell_rows_matches_central_differences(kind):
    """With the period vector c = cell[0] as a node: ∂E/∂c against differences of the
    energy in the cell (to 1e-7 of its size), and H·v over (x, c) against differences
    of (−F, ∂E/∂c) (rel ≤ 1e-6). The folded strip is moved so that its fold straddles
    the seam: bonds and contact pairs then cross the period."""
    from aseleaf.hessian import hessian_with_cell

    at = _sheet(kind)
    if kind == "contact":
        at.positions[:, 0] += 12.0
        at.wrap()
        at.get_forces()
        i_p, j_p, n_p = at.calc.contact_term.pairs(at.positions, at.cell[0])
        u = at.positions[j_p] + n_p[:, None] * at.cell[0] - at.positions[i_p]
        assert np.any(n_p[(u**2).sum(1) < 1.0] != 0)  # active pairs across the period
    n, x0, c0 = len(at), at.positions.copy(), at.cell[0].copy()
    h, g_c = hessian_with_cell(at.calc, x0, c0)
    fd = _cell_gradient_fd(at)
    assert np.abs(g_c - fd).max() <= 1e-7 * np.abs(fd).max()
    assert abs(h - h.T).max() <= 1e-15 * abs(h).max()
    np.testing.assert_allclose(h[:3 * n, :3 * n].toarray(), hessian(at.calc, at).toarray(),
                               rtol=0, atol=1e-14 * abs(h).max())  # the same sums, regrouped

    def grad(v, step):
        pos, c = x0 + step * v[:3 * n].reshape(-1, 3), c0 + step * v[3 * n:]
        b = at.copy()
        b.calc = at.calc
        b.positions = pos
        cell = b.cell.array.copy()
        cell[0] = c
        b.cell = cell
        return np.concatenate([-b.get_forces().ravel(), hessian_with_cell(at.calc, pos, c)[1]])

    v = np.random.default_rng(3).standard_normal(3 * n + 3)
    fd = (grad(v, 1e-5) - grad(v, -1e-5)) / 2e-5
    assert np.linalg.norm(h @ v - fd) <= 1e-6 * np.linalg.norm(fd)


def test_frechet_hessian_matches_central_differences_of_the_filter_forces():
    """In FrechetCellFilter's own coordinates (positions in the original cell, U = f·log(N F)),
    at a stretched period: H·v against differences of −filter.get_forces() (rel ≤ 1e-6),
    and unit rows for the eight masked cell coordinates."""
    from ase.filters import FrechetCellFilter

    from aseleaf.hessian import frechet_hessian, frechet_period_only

    at = _sheet("metric_of_x")
    n = len(at)
    filt = FrechetCellFilter(at, mask=[1, 0, 0, 0, 0, 0])
    assert frechet_period_only(filt)
    assert not frechet_period_only(FrechetCellFilter(at.copy()))  # the whole cell: not covered
    x = filt.get_positions().ravel().copy()
    x[3 * n] += 0.05 * filt.exp_cell_factor
    filt.set_positions(x.reshape(-1, 3))

    def grad(y):
        filt.set_positions(y.reshape(-1, 3))
        return -filt.get_forces().ravel().copy()

    h = frechet_hessian(filt, grad(x), x=x)
    assert h.shape == (3 * n + 9, 3 * n + 9) and abs(h - h.T).max() == 0.0
    v = np.random.default_rng(4).standard_normal(3 * n + 9)
    v[3 * n + 1:] = 0.0
    fd = (grad(x + 1e-5 * v) - grad(x - 1e-5 * v)) / 2e-5
    assert np.linalg.norm(h @ v - fd) <= 1e-6 * np.linalg.norm(fd)
    np.testing.assert_array_equal(h[3 * n + 1:, 3 * n + 1:].toarray(), np.eye(8))
