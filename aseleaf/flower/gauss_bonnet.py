"""The Gauss–Bonnet buckling criterion of a flower (Sec. II): the bound and both sides of Eq. `G-B`.

If a cylinder (:mod:`aseleaf.flower.cylinder_grid`) stays axisymmetric, its rim is a
circle of radius R∞√g_xx(0), its geodesic curvature is at most the circle's
curvature, and Gauss–Bonnet (Eq. `G-B`) turns that into the bound
|R∞ ∂√g_xx(0)/∂y| ≤ 1 (Eq. `G-B6`); beyond it the rim must ripple.

Sign conventions: the surface normal is material x̂ × ŷ; geodesic curvature
κ_g of a boundary is positive when it turns toward the sheet (the outer circle
of a flat annulus has ∮κ_g ds = +2π, the inner one −2π), so for the annulus
∫K dA + ∮_rim κ_g ds + ∮_far κ_g ds = 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from ase import Atoms

from ..errors import InputError
from ..metric import Metric, YProfile, from_dict, y_profile
from .cylinder_grid import as_grid, cylinder_radius, cylinder_sheet, grid_faces, mid_surface

__all__ = ["gauss_bonnet_bound", "axisymmetric_profile", "angle_sums", "GaussBonnet",
           "gauss_bonnet"]


# ---------------------------------------------------------------------------
# The bound, Eq. `G-B6`, and the axisymmetric embedding it comes from
# ---------------------------------------------------------------------------
def _profile(metric: Metric) -> YProfile:
    """√g_xx(y) and its slope (Eq. `G-B6`), or a clear error for a metric without one."""
    try:
        return y_profile(metric)
    except InputError as exc:
        raise InputError(f"the Gauss–Bonnet bound needs √g_xx of y alone with g_yy = 1 "
                         f"({exc})") from None


def _dsqrt_gxx(metric: Metric, y: np.ndarray) -> np.ndarray:
    """∂√g_xx/∂y for a metric whose √g_xx depends on y alone (Eq. `G-B6`'s slope)."""
    y = np.asarray(y, dtype=float)
    return np.broadcast_to(_profile(metric).dsqrt_gxx(y), y.shape).astype(float)


def _sqrt_gxx(metric: Metric, y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    return np.broadcast_to(_profile(metric).sqrt_gxx(y), y.shape).astype(float)


def gauss_bonnet_bound(metric: Metric | dict, R_inf: float, y: float = 0.0) -> float:
    """|R∞ ∂√g_xx/∂y| at the rim y (Eq. `G-B6`): above 1 an axisymmetric cylinder is impossible.

    ``R_inf`` is the radius where √g_xx = 1, nx·a/2π for :func:`aseleaf.cylinder`.
    For Fig. `trumpet`, R∞ = 300/2π: √g_xx = 1/(1 + 2πy/300) gives 1 and
    1/(1 + y/2) gives 23.87.

    Parameters
    ----------
    metric : Metric or dict
        A metric whose √g_xx depends on y alone.
    R_inf : float
        R∞ > 0.
    y : float
        The rim's material y.

    Returns
    -------
    float
        The bound.

    Raises
    ------
    InputError
        For a metric without √g_xx(y), or a bad radius.

    Examples
    --------
    >>> import math
    >>> from aseleaf.metric import parse
    >>> print(gauss_bonnet_bound(parse("1/(1 + y/2)"), R_inf=300 / (2 * math.pi)))
    23.87
    """
    metric = from_dict(metric)
    _check_radius(R_inf)
    return float(abs(R_inf * _dsqrt_gxx(metric, np.array([float(y)]))[0]))


def _check_radius(R_inf: Any) -> None:
    if isinstance(R_inf, bool) or not isinstance(R_inf, int | float | np.integer | np.floating) \
            or not math.isfinite(R_inf) or R_inf <= 0:
        raise InputError(f"R_inf must be a positive number (the cylinder radius nx·a/2π), "
                         f"got {R_inf!r}")


def axisymmetric_profile(metric: Metric | dict, R_inf: float,
                         y_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Radius r(y) = R∞√g_xx(y) and height z(y) of the surface of revolution with this metric.

    Meridians have g_yy = 1, so dz/dy = √(1 − (R∞ ∂√g_xx/∂y)²), with z = 0
    at the first y and growing along the meridian; it exists only where the
    bound of Eq. `G-B6` is ≤ 1. The exact embedding the tests check
    Gauss–Bonnet against.

    Parameters
    ----------
    metric : Metric or dict
        A metric whose √g_xx depends on y alone.
    R_inf : float
        R∞ > 0.
    y_j : numpy.ndarray
        Ascending material y of the rows.

    Returns
    -------
    r_j, z_j : numpy.ndarray
        Radius and height of each row.
    """
    from scipy.integrate import cumulative_trapezoid

    metric = from_dict(metric)
    _check_radius(R_inf)
    y_j = np.asarray(y_j, dtype=float)
    if y_j.ndim != 1 or len(y_j) < 2 or np.any(np.diff(y_j) <= 0):
        raise InputError(f"y_j must be a strictly increasing 1-D array of ≥ 2 rows, got "
                         f"shape {y_j.shape}")
    slope_j = R_inf * _dsqrt_gxx(metric, y_j)
    if np.any(np.abs(slope_j) > 1):
        j = int(np.argmax(np.abs(slope_j)))
        raise InputError(f"no axisymmetric embedding: |R∞ ∂√g_xx/∂y| = {abs(slope_j[j]):.4g} "
                         f"> 1 at y = {y_j[j]:.4g} (Eq. G-B6)")
    # integrate on a fine grid so that coarse rows still get an accurate height
    y_q = np.linspace(y_j[0], y_j[-1], 64 * len(y_j))
    dz_q = np.sqrt(np.clip(1.0 - (R_inf * _dsqrt_gxx(metric, y_q)) ** 2, 0.0, None))
    z_q = cumulative_trapezoid(dz_q, y_q, initial=0.0)
    return R_inf * _sqrt_gxx(metric, y_j), np.interp(y_j, y_q, z_q)


# ---------------------------------------------------------------------------
# Both sides of Eq. `G-B` on the mesh of the mid-surface
# ---------------------------------------------------------------------------
def angle_sums(vertices_v3: np.ndarray, faces_f3: np.ndarray) -> np.ndarray:
    """Σ of the triangle corner angles at each vertex (the angle-defect ingredient of Eq. `G-B`).

    Parameters
    ----------
    vertices_v3 : numpy.ndarray
        (V, 3) vertices.
    faces_f3 : numpy.ndarray
        (F, 3) triangles.

    Returns
    -------
    numpy.ndarray
        (V,) angle sums, radians: 2π at an interior vertex of a flat mesh.
    """
    theta_v = np.zeros(len(vertices_v3))
    for c in range(3):
        a, b, d = faces_f3[:, c], faces_f3[:, (c + 1) % 3], faces_f3[:, (c + 2) % 3]
        u_f3, w_f3 = vertices_v3[b] - vertices_v3[a], vertices_v3[d] - vertices_v3[a]
        angle_f = np.arctan2(np.linalg.norm(np.cross(u_f3, w_f3), axis=1),
                             np.einsum("ij,ij->i", u_f3, w_f3))
        theta_v += np.bincount(a, weights=angle_f, minlength=len(vertices_v3))
    return theta_v


@dataclass
class GaussBonnet:
    """Both sides of Gauss–Bonnet (Eq. `G-B`) on the mesh of a closed cylinder (an annulus).

    ``K_total`` = ∫K dA, the sum of the interior angle defects 2π − Σθ;
    ``kg_rim`` and ``kg_far`` = ∮κ_g ds around the rim and the far end, the
    sums of the boundary angle defects π − Σθ (the turning of the boundary
    with its triangles unfolded into a plane). For an annulus
    ∫K dA + ∮_rim + ∮_far = 0 (``residual``); on a mesh this holds to round-off
    whatever the shape, so it checks the mesh, not the physics. The physics is
    in ``*_metric``: what the imposed metric prescribes for a sheet that
    realises it, Eqs. `G-B3`–`G-B5`, ∮κ_g ds = −2πR∞ ∂√g_xx/∂y at the rim and
    +2πR∞ ∂√g_xx/∂y at the far end, taken half a row inside each boundary
    because a boundary vertex's angle defect also holds the curvature of the
    half row of triangles next to it.

    Attributes
    ----------
    K_total : float
        ∫K dA of the mesh.
    kg_rim, kg_far : float
        ∮κ_g ds around the rim and the far end.
    residual : float
        K_total + kg_rim + kg_far (≈ 0).
    K_metric, kg_rim_metric, kg_far_metric : float or None
        What the metric prescribes (None without one).
    """

    K_total: float
    kg_rim: float
    kg_far: float
    residual: float
    K_metric: float | None = None
    kg_rim_metric: float | None = None
    kg_far_metric: float | None = None

    def todict(self) -> dict[str, Any]:
        return asdict(self)


def gauss_bonnet(surface: Atoms | np.ndarray, metric: Metric | dict | None = None,
                 R_inf: float | None = None, y_j: np.ndarray | None = None) -> GaussBonnet:
    """Integrated Gaussian curvature and rim/far-end geodesic curvature (Eq. `G-B`).

    ``surface`` is a relaxed cylinder (metric, R∞ and rows taken from it) or
    a mid-surface grid (ny, nx, 3) with row 0 the rim; give ``metric``,
    ``R_inf`` and the rows' material ``y_j`` to get the metric's predictions
    (Eqs. `G-B3`–`G-B5`). The mesh is :func:`aseleaf.flower.cylinder_grid.grid_faces`.

    Parameters
    ----------
    surface : ase.Atoms or numpy.ndarray
        A relaxed cylinder, or its mid-surface grid (ny, nx, 3), row 0 the rim.
    metric : Metric or dict, optional
        With a grid: the metric whose predictions to add.
    R_inf : float, optional
        With a grid and ``metric``: R∞.
    y_j : numpy.ndarray, optional
        With a grid and ``metric``: the rows' material y.

    Returns
    -------
    GaussBonnet
        Both sides of Eq. `G-B`, and the metric's predictions when known.
    """
    if isinstance(surface, Atoms):
        sheet, metric = cylinder_sheet(surface)
        grid_ji3, y_j = mid_surface(surface)
        R_inf = cylinder_radius(sheet)
    else:
        grid_ji3 = as_grid(surface)
    ny, nx, _ = grid_ji3.shape
    theta_ji = angle_sums(grid_ji3.reshape(-1, 3), grid_faces(grid_ji3)).reshape(ny, nx)
    K_total = float((2 * math.pi - theta_ji[1:-1]).sum())
    kg_rim = float((math.pi - theta_ji[0]).sum())
    kg_far = float((math.pi - theta_ji[-1]).sum())
    out = GaussBonnet(K_total=K_total, kg_rim=kg_rim, kg_far=kg_far,
                      residual=K_total + kg_rim + kg_far)
    if metric is not None and R_inf is not None and y_j is not None:
        _add_metric_sides(out, from_dict(metric), R_inf, np.asarray(y_j, dtype=float), ny)
    return out


def _add_metric_sides(out: GaussBonnet, metric: Metric, R_inf: float, y_j: np.ndarray,
                      ny: int) -> None:
    """The metric's ∮κ_g ds at rim and far end (Eqs. `G-B3`–`G-B5`), half a row inside."""
    if y_j.shape != (ny,):
        raise InputError(f"y_j must give the material y of each of the {ny} rows, got "
                         f"shape {y_j.shape}")
    y_in = np.array([0.5 * (y_j[0] + y_j[1]), 0.5 * (y_j[-2] + y_j[-1])])
    d_rim, d_far = _dsqrt_gxx(metric, y_in)
    out.kg_rim_metric = float(-2 * math.pi * R_inf * d_rim)
    out.kg_far_metric = float(2 * math.pi * R_inf * d_far)
    out.K_metric = -(out.kg_rim_metric + out.kg_far_metric)
