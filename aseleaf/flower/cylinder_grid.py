"""The mid-surface of a closed cylinder as a grid (ny, nx, 3), row 0 the rim (Sec. II).

A cylinder from :func:`aseleaf.cylinder` has material x around the axis
(circumference nx·a, R∞ = nx·a/2π) and material y along it; row 0 (the
lowest y) is the *rim*, the last row the *far end*. Its mid-surface is
:func:`aseleaf.mesh.vertices` (the mean over layers of each (row, column)
site) reshaped to ``grid_ji3``, and its triangles are
:func:`aseleaf.mesh.faces` with the seam closed: vertex j·nx + i,
counter-clockwise in material (x, y), so face normals are material x̂ × ŷ.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from ase import Atoms

from .. import mesh
from ..errors import InputError
from ..metric import Metric, from_dict

__all__ = ["cylinder_sheet", "cylinder_radius", "mid_surface", "as_grid", "grid_faces"]


def cylinder_sheet(atoms: Atoms) -> tuple[dict[str, Any], Metric]:
    """(sheet, metric) of a cylinder's Atoms; anything else is refused.

    Parameters
    ----------
    atoms : ase.Atoms
        A cylinder of :func:`aseleaf.cylinder` or :func:`aseleaf.load`.

    Returns
    -------
    sheet : dict
        Its :class:`~aseleaf.lattice.SheetSpec` fields.
    metric : aseleaf.metric.Metric
        Its metric.

    Raises
    ------
    InputError
        For Atoms without a LeafCalculator, or a strip.
    """
    params = getattr(getattr(atoms, "calc", None), "parameters", None) or {}
    sheet = params.get("sheet")
    if not sheet or "metric" not in params:
        raise InputError("flower diagnostics need a cylinder from aseleaf.cylinder or "
                         "aseleaf.load (its LeafCalculator carries the sheet and metric)")
    if sheet.get("geometry") != "cylinder":
        raise InputError(f"flower diagnostics need a cylinder; this sheet's geometry is "
                         f"{sheet.get('geometry')!r}")
    mesh.grid_shape(atoms)  # nx·ny·layers atoms
    return sheet, from_dict(params["metric"])


def cylinder_radius(sheet: dict[str, Any]) -> float:
    """R∞ = nx·a/2π, the radius at which √g_xx = 1.

    Parameters
    ----------
    sheet : dict
        The sheet's fields (``nx``, ``a``).

    Returns
    -------
    float
        R∞.

    Examples
    --------
    >>> print(cylinder_radius({"nx": 300}))          # Fig. `trumpet`
    47.746
    """
    return sheet["nx"] * sheet.get("a", 1.0) / (2 * math.pi)


def mid_surface(atoms: Atoms) -> tuple[np.ndarray, np.ndarray]:
    """(grid_ji3, y_j): :func:`aseleaf.mesh.vertices` as rows j and columns i, and rows' material y.

    Row 0 is the rim. The material y of a row is that of its mid-surface
    vertices (for two layers a/(2√3) above the row of layer 0).

    Parameters
    ----------
    atoms : ase.Atoms
        A cylinder of :func:`aseleaf.cylinder` or :func:`aseleaf.load`.

    Returns
    -------
    grid_ji3 : numpy.ndarray
        (ny, nx, 3) mid-surface vertices.
    y_j : numpy.ndarray
        (ny,) material y of each row.

    Raises
    ------
    InputError
        For a strip, or atoms not in the lattice's order.
    """
    cylinder_sheet(atoms)
    nx, ny, _, _, _ = mesh.grid_shape(atoms)
    grid_ji3 = mesh.vertices(atoms).reshape(ny, nx, 3)
    X_ji3 = mesh.vertices(atoms, material=True).reshape(ny, nx, 3)
    if np.any(np.diff(X_ji3[..., 0], axis=1) <= 0) or np.any(np.diff(X_ji3[..., 1], axis=0) <= 0):
        raise InputError("the atoms are not in the lattice's layer, row, column order")
    return grid_ji3, X_ji3[:, 0, 1]


def as_grid(surface: Atoms | np.ndarray) -> np.ndarray:
    """The mid-surface grid (ny ≥ 2, nx ≥ 3, 3) of a cylinder's Atoms, or a grid checked.

    Parameters
    ----------
    surface : ase.Atoms or numpy.ndarray
        A cylinder, or a grid (ny, nx, 3).

    Returns
    -------
    numpy.ndarray
        The grid.

    Raises
    ------
    InputError
        For a grid of another shape.
    """
    if isinstance(surface, Atoms):
        return mid_surface(surface)[0]
    grid_ji3 = np.asarray(surface, dtype=float)
    if grid_ji3.ndim != 3 or grid_ji3.shape[2] != 3 or grid_ji3.shape[0] < 2 \
            or grid_ji3.shape[1] < 3:
        raise InputError(f"a mid-surface grid has shape (ny ≥ 2, nx ≥ 3, 3), got "
                         f"{grid_ji3.shape}")
    return grid_ji3


def grid_faces(grid_ji3: np.ndarray) -> np.ndarray:
    """Triangles (F, 3) of the grid, closed in x: :func:`aseleaf.mesh.faces` of a cylinder.

    Parameters
    ----------
    grid_ji3 : numpy.ndarray
        (ny, nx, 3) mid-surface grid.

    Returns
    -------
    numpy.ndarray
        (F, 3) vertex indices into the flattened grid.
    """
    ny, nx, _ = grid_ji3.shape
    return mesh.faces(nx, ny, closed_seam=True)
