"""aseleaf.stability: the lowest eigenpairs of the Hessian, minima and saddles, escape."""

import json

import numpy as np
import pytest

import aseleaf
from aseleaf.cli import main
from aseleaf.hessian import hessian
from aseleaf.stability import rigid_modes, stability


def _dense_off_rigid(at):
    """Eigenvalues of P H P, P the projector off the rigid modes, by dense eigh (rigid 0s out)."""
    h = hessian(at.calc, at).toarray()
    r = rigid_modes(at)
    p = np.eye(len(h)) - r.T @ r
    w = np.linalg.eigvalsh(p @ h @ p)
    keep = np.ones(len(w), dtype=bool)
    keep[np.argsort(np.abs(w))[:len(r)]] = False  # the rigid modes' zeros
    return np.sort(w[keep]), len(r)


def _compressed_flat():
    """A flat x-periodic strip whose rows are 10 % longer than the period: flat is a
    stationary point (z-symmetric forces), and a saddle, the sheet wants to buckle."""
    at = aseleaf.strip(16, 5, "1.1", period=16.0, noise=0)
    r = aseleaf.relax(at, fmax=1e-9, steps=3000, progress=False, handle_signals=False)
    assert r.converged and np.ptp(at.positions[:, 2]) < 0.85  # still flat (layer spacing)
    return at


@pytest.mark.parametrize("make,n_rigid", [
    (lambda: aseleaf.strip(9, 5, "1 - y/20", noise=0.15, seed=2), 6),
    (lambda: aseleaf.strip(12, 5, "1 - y/20", period=10.5, noise=0.15, seed=2), 4),
    (lambda: aseleaf.cylinder(12, 4, "1", noise=0.15, seed=2), 6),
    (lambda: aseleaf.strip(8, 6, "1", noise=0.0), 6),
])
def test_lowest_eigenvalues_match_dense_diagonalisation(make, n_rigid):
    at = make()
    st = stability(at, k=4)
    dense, n = _dense_off_rigid(at)
    assert n == n_rigid == len(st.rigid)
    np.testing.assert_allclose(st.eigenvalues, dense[:4], rtol=1e-7,
                               atol=1e-9 * np.abs(dense).max())
    h, r = hessian(at.calc, at), rigid_modes(at)
    for lam, mode in zip(st.eigenvalues, st.modes, strict=True):
        v = mode.ravel()
        assert np.linalg.norm(v) == pytest.approx(1.0)
        assert np.abs(r @ v).max() < 1e-10
        phpv = h @ v - r.T @ (r @ (h @ v))  # PHP v for v off the rigid modes
        assert np.linalg.norm(phpv - lam * v) < 1e-6 * np.abs(dense).max()


def test_rest_sheet_is_a_minimum_with_zero_rigid_modes():
    at = aseleaf.strip(8, 6, "1", noise=0.0)
    st = stability(at, k=2)
    assert st.minimum and st.lowest > 1e-3 and np.abs(st.rigid).max() < 1e-12


def test_compressed_flat_strip_is_a_saddle_whose_mode_buckles_it():
    at = _compressed_flat()
    st = stability(at, k=2)
    dense, _ = _dense_off_rigid(at)
    assert not st.minimum and st.lowest == pytest.approx(dense[0], rel=1e-8) and dense[0] < -0.1
    mode = st.modes[0]
    assert (mode[:, 2] ** 2).sum() > 0.9  # out of the plane
    assert "saddle" in st.describe(at) and "wave number" in st.describe(at)


def test_escape_steps_off_the_saddle_to_a_lower_minimum():
    at = _compressed_flat()
    e_saddle = at.get_potential_energy()
    r = aseleaf.relax(at, fmax=1e-8, steps=5000, optimizer="LeafNewton", escape=True,
                      progress=False, handle_signals=False)
    assert r.converged and r.escapes >= 1 and r.lambda_min > -1e-6
    assert r.energy < 0.5 * e_saddle and np.ptp(at.positions[:, 2]) > 2.0
    assert stability(at, k=1).minimum


def test_escape_at_a_minimum_only_reports_lambda_min():
    at = aseleaf.strip(8, 6, "1", noise=0.0)
    r = aseleaf.relax(at, fmax=1e-6, escape=True, progress=False, handle_signals=False)
    assert r.escapes == 0 and r.lambda_min == pytest.approx(stability(at, k=1).lowest)


def test_info_says_minimum_or_saddle(tmp_path, capsys):
    at = _compressed_flat()
    path = tmp_path / "flat.traj"
    at.write(path)
    assert main(["info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["stability"] == "saddle" and info["lambda_min"] < -0.1
    assert "wave number" in info["lowest_mode"]
    assert main(["info", str(path), "--json", "--no-stability"]) == 0
    assert "stability" not in json.loads(capsys.readouterr().out)


def test_bad_k_is_refused():
    from aseleaf.errors import InputError

    with pytest.raises(InputError, match="k must be an integer from 1 to"):
        stability(aseleaf.strip(8, 6, "1"), k=0)
