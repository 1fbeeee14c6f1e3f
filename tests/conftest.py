"""Shared test helpers."""

import matplotlib.image
import numpy as np
import pytest


def _is_picture(path, min_colours=20):
    """A real PNG with more than a blank canvas in it: at least ``min_colours`` colours."""
    assert path.is_file() and path.stat().st_size > 5_000
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and min(img.shape[:2]) > 100
    colours = np.unique(np.round(img[..., :3] * 255).reshape(-1, 3), axis=0)
    return len(colours) >= min_colours


@pytest.fixture
def is_picture():
    """``is_picture(path, min_colours=20)``: see :func:`_is_picture`."""
    return _is_picture


def _check_rigid_motions(at, fresh_calculator: bool = False) -> None:
    """E unchanged by a translation and a rotation (cell too); the forces rotate with the sheet.

    ``fresh_calculator``: the moved copy gets a new calculator rebuilt by ``todict()``
    (so nothing cached, e.g. a neighbour list, carries over); else it shares ``at``'s.
    """
    from aseleaf import LeafCalculator

    e0, f0 = at.get_potential_energy(), at.get_forces()
    t = at.copy()
    t.calc = LeafCalculator(**at.calc.todict()) if fresh_calculator else at.calc
    t.translate([0.3, -1.7, 2.2])
    assert t.get_potential_energy() == pytest.approx(e0, rel=1e-12)
    t.rotate(37.0, (1, 2, 3), center="COM", rotate_cell=True)
    assert t.get_potential_energy() == pytest.approx(e0, rel=1e-11)
    R = np.linalg.lstsq(at.positions - at.positions.mean(0), t.positions - t.positions.mean(0),
                        rcond=None)[0]
    np.testing.assert_allclose(t.get_forces(), f0 @ R, atol=1e-9 * np.abs(f0).max())


def _check_period_shifts(at) -> None:
    """E unchanged when atoms move by whole periods, and after ``atoms.wrap()``."""
    e0 = at.get_potential_energy()
    rng = np.random.default_rng(3)
    idx = rng.choice(len(at), size=10, replace=False)
    at.positions[idx] += np.outer(rng.integers(-2, 3, size=10), at.cell[0])
    assert at.get_potential_energy() == pytest.approx(e0, rel=1e-12)
    at.wrap()
    assert at.get_potential_energy() == pytest.approx(e0, rel=1e-12)


@pytest.fixture
def check_rigid_motions():
    """``check_rigid_motions(atoms, fresh_calculator=False)``: see :func:`_check_rigid_motions`."""
    return _check_rigid_motions


@pytest.fixture
def check_period_shifts():
    """``check_period_shifts(atoms)``: see :func:`_check_period_shifts`."""
    return _check_period_shifts


def _moved_module_warns(old: str, new: str, fragment: str) -> int:
    """In a fresh process (where ``old`` is imported anew): import module ``old``, check that it
    gives the very objects of ``new.__all__``, and count its DeprecationWarnings naming
    ``fragment``."""
    import subprocess
    import sys

    code = (f"import warnings, importlib\n"
            f"with warnings.catch_warnings(record=True) as w:\n"
            f"    warnings.simplefilter('always')\n"
            f"    old = importlib.import_module({old!r})\n"
            f"new = importlib.import_module({new!r})\n"
            f"assert new.__all__ and all(getattr(old, n) is getattr(new, n) for n in new.__all__)\n"
            f"print(sum(issubclass(x.category, DeprecationWarning) and {fragment!r} "
            f"in str(x.message) for x in w))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return int(out.split()[-1])


@pytest.fixture
def moved_module_warns():
    """``moved_module_warns(old, new, fragment)``: see :func:`_moved_module_warns`."""
    return _moved_module_warns
