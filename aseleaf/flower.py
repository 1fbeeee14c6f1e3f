"""Flowers: a sheet closed into a cylinder and the Gauss–Bonnet buckling criterion (Sec. II).

A cylinder from :func:`aseleaf.cylinder` has material x around the axis
(circumference nx·a, R∞ = nx·a/2π) and material y along it; row 0 (the
lowest y) is the *rim*, the last row the *far end*. If the sheet stays
axisymmetric, the rim is a circle of radius R∞√g_xx(0), its geodesic
curvature is at most the circle's curvature, and Gauss–Bonnet (Eq. `G-B`)
turns that into the bound |R∞ ∂√g_xx(0)/∂y| ≤ 1 (Eq. `G-B6`); beyond it the
rim must ripple.

Everything here works on the *mid-surface*: the mean over layers of each
(row, column) site, an (ny, nx, 3) grid ``grid_ji3`` closed in x, meshed by
the lattice's own triangles. Functions take either that grid or the relaxed
cylinder's Atoms. Sign conventions: the surface normal is material x̂ × ŷ;
geodesic curvature κ_g of a boundary is positive when it turns toward the
sheet (the outer circle of a flat annulus has ∮κ_g ds = +2π, the inner one
−2π), so for the annulus ∫K dA + ∮_rim κ_g ds + ∮_far κ_g ds = 0.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from ase import Atoms

from .errors import InputError
from .metric import DiagonalMetric, Expression, Metric, from_dict

__all__ = [
    "gauss_bonnet_bound",
    "axisymmetric_profile",
    "mid_surface",
    "mesh_faces",
    "angle_sums",
    "GaussBonnet",
    "gauss_bonnet",
    "Rim",
    "rim_curve",
    "rim_planarity",
    "count_waves",
    "rim_spectrum",
    "ripples",
    "diagnose",
    "STAGES",
    "Buckling",
    "buckle",
]

#: below this amplitude (in units of the lattice constant a) a rim has no ripples
RIPPLE_THRESHOLD = 0.05


# ---------------------------------------------------------------------------
# The bound, Eq. `G-B6`, and the axisymmetric embedding it comes from
# ---------------------------------------------------------------------------
def _dsqrt_gxx(metric: Metric, y: np.ndarray) -> np.ndarray:
    """∂√g_xx/∂y for a metric whose √g_xx depends on y alone."""
    y = np.asarray(y, dtype=float)
    if isinstance(metric, DiagonalMetric):
        return np.asarray(metric.dsqrt_gxx(y), dtype=float)
    if isinstance(metric, Expression):
        x_k = np.linspace(0.0, 10.0, 5)
        y0 = float(np.ravel(y)[0])
        s_k = np.concatenate([np.broadcast_to(metric.sqrt_gxx(x_k, np.full_like(x_k, yk)),
                                              x_k.shape) for yk in (y0, y0 + 1.0)]).reshape(2, 5)
        if np.ptp(s_k, axis=1).max() > 1e-12 * max(1.0, float(np.abs(s_k).max())):
            raise InputError(f"the Gauss–Bonnet bound needs √g_xx of y alone; {metric.text!r} "
                             "depends on x")
        h = 1e-5 * np.maximum(1.0, np.abs(y))
        zero = np.zeros_like(y)
        return (metric.sqrt_gxx(zero, y + h) - metric.sqrt_gxx(zero, y - h)) / (2 * h)
    raise InputError(f"the Gauss–Bonnet bound needs a metric with √g_xx(y) and g_yy = 1 "
                     f"(linear, exponentials, inverse, table or expression), got {metric!r}")


def _sqrt_gxx(metric: Metric, y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float)
    _dsqrt_gxx(metric, y[:1])  # refuses metrics without a √g_xx(y)
    if isinstance(metric, Expression):
        return np.broadcast_to(metric.sqrt_gxx(np.zeros_like(y), y), y.shape).astype(float)
    return np.asarray(metric.sqrt_gxx(y), dtype=float)


def gauss_bonnet_bound(metric: Metric | dict, R_inf: float, y: float = 0.0) -> float:
    """|R∞ ∂√g_xx/∂y| at the rim y (Eq. `G-B6`): above 1 an axisymmetric cylinder is impossible.

    ``R_inf`` is the radius where √g_xx = 1, nx·a/2π for :func:`aseleaf.cylinder`.
    For Fig. `trumpet`, R∞ = 300/2π: √g_xx = 1/(1 + 2πy/300) gives 1 and
    1/(1 + y/2) gives 23.87.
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
    y_f = np.linspace(y_j[0], y_j[-1], 64 * len(y_j))
    dz_f = np.sqrt(np.clip(1.0 - (R_inf * _dsqrt_gxx(metric, y_f)) ** 2, 0.0, None))
    z_f = cumulative_trapezoid(dz_f, y_f, initial=0.0)
    return R_inf * _sqrt_gxx(metric, y_j), np.interp(y_j, y_f, z_f)


# ---------------------------------------------------------------------------
# The mid-surface and its mesh
# ---------------------------------------------------------------------------
def _cylinder_sheet(atoms: Atoms) -> tuple[dict[str, Any], Metric]:
    params = getattr(getattr(atoms, "calc", None), "parameters", None) or {}
    sheet = params.get("sheet")
    if not sheet or "metric" not in params:
        raise InputError("flower diagnostics need a cylinder from aseleaf.cylinder or "
                         "aseleaf.load (its LeafCalculator carries the sheet and metric)")
    if sheet.get("geometry") != "cylinder":
        raise InputError(f"flower diagnostics need a cylinder; this sheet's geometry is "
                         f"{sheet.get('geometry')!r}")
    if len(atoms) != sheet["nx"] * sheet["ny"] * sheet["layers"]:
        raise InputError(f"{len(atoms)} atoms do not make a {sheet['layers']}×{sheet['ny']}"
                         f"×{sheet['nx']} cylinder")
    return sheet, from_dict(params["metric"])


def mid_surface(atoms: Atoms) -> tuple[np.ndarray, np.ndarray]:
    """(grid_ji3, y_j): the mean over layers of each (row j, column i) site, and its material y.

    Atoms of a sheet are ordered layer, row, column (:mod:`aseleaf.lattice`);
    row 0 is the rim.
    """
    sheet, _ = _cylinder_sheet(atoms)
    shape = (sheet["layers"], sheet["ny"], sheet["nx"])
    grid_ji3 = atoms.positions.reshape(*shape, 3).mean(axis=0)
    material = atoms.arrays.get("material")
    if material is None:
        material = atoms.calc.lattice.material_i3
    X_kji3 = np.asarray(material).reshape(*shape, 3)
    if np.any(np.diff(X_kji3[..., 0], axis=2) <= 0) or np.any(np.diff(X_kji3[..., 1], axis=1)
                                                               <= 0):
        raise InputError("the atoms are not in the lattice's layer, row, column order")
    return grid_ji3, X_kji3[:, :, 0, 1].mean(axis=0)


def _as_grid(surface: Atoms | np.ndarray) -> np.ndarray:
    if isinstance(surface, Atoms):
        return mid_surface(surface)[0]
    grid = np.asarray(surface, dtype=float)
    if grid.ndim != 3 or grid.shape[2] != 3 or grid.shape[0] < 2 or grid.shape[1] < 3:
        raise InputError(f"a mid-surface grid has shape (ny ≥ 2, nx ≥ 3, 3), got {grid.shape}")
    return grid


def mesh_faces(nx: int, ny: int) -> np.ndarray:
    """Triangles (n_t, 3) of the lattice's rows, closed in x, vertex j·nx + i.

    Row j sits at x = i + (j mod 2)/2 (:mod:`aseleaf.lattice`); every
    triangle is counter-clockwise in material (x, y), so its normal is x̂ × ŷ.
    """
    if nx < 3 or ny < 2:
        raise InputError(f"a closed mesh needs nx ≥ 3 and ny ≥ 2, got nx={nx}, ny={ny}")
    i = np.arange(nx)
    faces = []
    for j in range(ny - 1):
        lo, hi = j * nx, (j + 1) * nx
        nxt = (i + 1) % nx
        if j % 2 == 0:  # the upper row is shifted by +1/2: above i lie i−1 and i
            faces.append(np.column_stack([lo + i, lo + nxt, hi + i]))
            faces.append(np.column_stack([lo + i, hi + i, hi + (i - 1) % nx]))
        else:           # the lower row is shifted: above i lie i and i+1
            faces.append(np.column_stack([lo + i, lo + nxt, hi + nxt]))
            faces.append(np.column_stack([lo + i, hi + nxt, hi + i]))
    return np.concatenate(faces).astype(np.int64)


def angle_sums(vertices_v3: np.ndarray, faces_t3: np.ndarray) -> np.ndarray:
    """Σ of the triangle corner angles at each vertex (the angle-defect ingredient)."""
    theta_v = np.zeros(len(vertices_v3))
    for c in range(3):
        a, b, d = faces_t3[:, c], faces_t3[:, (c + 1) % 3], faces_t3[:, (c + 2) % 3]
        u, w = vertices_v3[b] - vertices_v3[a], vertices_v3[d] - vertices_v3[a]
        ang = np.arctan2(np.linalg.norm(np.cross(u, w), axis=1), np.einsum("ij,ij->i", u, w))
        theta_v += np.bincount(a, weights=ang, minlength=len(vertices_v3))
    return theta_v


def _vertex_normals(vertices_v3: np.ndarray, faces_t3: np.ndarray) -> np.ndarray:
    """Area-weighted unit normals at the vertices."""
    cross_t3 = np.cross(vertices_v3[faces_t3[:, 1]] - vertices_v3[faces_t3[:, 0]],
                        vertices_v3[faces_t3[:, 2]] - vertices_v3[faces_t3[:, 0]])
    n_v3 = np.zeros_like(vertices_v3)
    for c in range(3):
        np.add.at(n_v3, faces_t3[:, c], cross_t3)
    return n_v3 / np.linalg.norm(n_v3, axis=1, keepdims=True)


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
    ``R_inf`` and the rows' material ``y_j`` to get the metric's predictions.
    """
    if isinstance(surface, Atoms):
        sheet, metric = _cylinder_sheet(surface)
        grid, y_j = mid_surface(surface)
        R_inf = sheet["nx"] * sheet.get("a", 1.0) / (2 * math.pi)
    else:
        grid = _as_grid(surface)
    ny, nx, _ = grid.shape
    theta_ji = angle_sums(grid.reshape(-1, 3), mesh_faces(nx, ny)).reshape(ny, nx)
    K_total = float((2 * math.pi - theta_ji[1:-1]).sum())
    kg_rim = float((math.pi - theta_ji[0]).sum())
    kg_far = float((math.pi - theta_ji[-1]).sum())
    out = GaussBonnet(K_total=K_total, kg_rim=kg_rim, kg_far=kg_far,
                      residual=K_total + kg_rim + kg_far)
    if metric is not None and R_inf is not None and y_j is not None:
        y_j = np.asarray(y_j, dtype=float)
        if y_j.shape != (ny,):
            raise InputError(f"y_j must give the material y of each of the {ny} rows, got "
                             f"shape {y_j.shape}")
        y_in = np.array([0.5 * (y_j[0] + y_j[1]), 0.5 * (y_j[-2] + y_j[-1])])
        d_rim, d_far = _dsqrt_gxx(from_dict(metric), y_in)
        out.kg_rim_metric = float(-2 * math.pi * R_inf * d_rim)
        out.kg_far_metric = float(2 * math.pi * R_inf * d_far)
        out.K_metric = -(out.kg_rim_metric + out.kg_far_metric)
    return out


# ---------------------------------------------------------------------------
# The rim: its curve in the frame of the axis, planarity, ripples
# ---------------------------------------------------------------------------
@dataclass
class Rim:
    """The rim of the mid-surface in the frame of the cylinder's axis (arrays ``_r`` per rim point).

    ``center_3`` is the rim's centroid, ``axis_3`` the unit axis (pointing from
    the far end towards the rim); ``height_r`` the axial coordinate about the
    centroid, ``radius_r`` the distance from the axis, ``phi_r`` the angle
    about it (unwrapped, increasing along material x), ``normal_r3`` the
    surface's unit normals.
    """

    points_r3: np.ndarray
    normal_r3: np.ndarray
    center_3: np.ndarray
    axis_3: np.ndarray
    phi_r: np.ndarray
    height_r: np.ndarray
    radius_r: np.ndarray


def _axis(grid_ji3: np.ndarray) -> np.ndarray:
    """Unit axis of a closed cylinder grid, pointing from the far end to the rim.

    The sheet's vector area (½∮ r×dr around the rim minus the same around the
    far end) lies along the axis of any shape with an n-fold symmetry, n ≥ 2,
    and stays defined when the sheet splays flat; when the two ends enclose
    nearly equal areas it is lost in noise, and the line through the rows'
    centroids is used instead.
    """
    def vector_area(ring_r3):
        return 0.5 * np.cross(ring_r3, np.roll(ring_r3, -1, axis=0)).sum(axis=0)

    rim_3, far_3 = vector_area(grid_ji3[0]), vector_area(grid_ji3[-1])
    centroid_j3 = grid_ji3.mean(axis=1)
    along_3 = centroid_j3[0] - centroid_j3[-1]
    if np.linalg.norm(rim_3 - far_3) > 0.05 * max(np.linalg.norm(rim_3), np.linalg.norm(far_3)):
        axis_3 = rim_3 - far_3
    else:
        axis_3 = np.linalg.svd(centroid_j3 - centroid_j3.mean(axis=0))[2][0]
    sign = np.dot(axis_3, along_3) if np.linalg.norm(along_3) > 1e-9 else np.dot(axis_3, rim_3)
    axis_3 = axis_3 if sign >= 0 else -axis_3
    return axis_3 / np.linalg.norm(axis_3)


def _frame(points_r3: np.ndarray, center_3: np.ndarray, axis_3: np.ndarray):
    rel_r3 = points_r3 - center_3
    height_r = rel_r3 @ axis_3
    perp_r3 = rel_r3 - height_r[:, None] * axis_3
    e1 = perp_r3[np.argmax(np.linalg.norm(perp_r3, axis=1))]
    e1 = e1 / np.linalg.norm(e1)
    e2 = np.cross(axis_3, e1)
    phi_r = np.unwrap(np.arctan2(perp_r3 @ e2, perp_r3 @ e1))
    phi_r = phi_r - phi_r[0]
    if phi_r[-1] + (phi_r[-1] - phi_r[-2]) < 0:  # the axis points against the winding
        phi_r = -phi_r
    return phi_r, height_r, np.linalg.norm(perp_r3, axis=1)


def rim_curve(surface: Atoms | np.ndarray) -> Rim:
    """The rim (row 0 of the mid-surface, ordered along material x) about the fitted axis."""
    grid = _as_grid(surface)
    ny, nx, _ = grid.shape
    normal_r3 = _vertex_normals(grid.reshape(-1, 3), mesh_faces(nx, ny)).reshape(ny, nx, 3)[0]
    axis_3 = _axis(grid)
    center_3 = grid[0].mean(axis=0)
    phi_r, height_r, radius_r = _frame(grid[0], center_3, axis_3)
    return Rim(grid[0].copy(), normal_r3, center_3, axis_3, phi_r, height_r, radius_r)


def rim_planarity(surface: Atoms | np.ndarray | Rim, tol: float = 0.01) -> dict[str, Any]:
    """Whether the rim lies in one plane perpendicular to the axis (Fig. `trumpet` a).

    Returns ``height_ptp`` and ``height_rms`` (spread of the rim's axial
    coordinate), ``tilt_deg`` (angle between the normal of the rim's own
    best plane and the axis), ``splay`` (mean |n·axis| of the surface normal
    at the rim: 1 when the sheet at the rim lies in the plane perpendicular
    to the axis, the equality case of Eq. `G-B2`; 0 for a straight cylinder),
    ``radius`` (mean rim radius) and ``planar`` = height_ptp < tol·radius.
    """
    rim = surface if isinstance(surface, Rim) else rim_curve(surface)
    if not (isinstance(tol, int | float) and tol > 0):
        raise InputError(f"tol must be a positive fraction of the rim radius, got {tol!r}")
    rel_r3 = rim.points_r3 - rim.points_r3.mean(axis=0)
    plane_normal = np.linalg.svd(rel_r3, full_matrices=False)[2][-1]
    tilt = math.degrees(math.acos(min(1.0, abs(float(plane_normal @ rim.axis_3)))))
    radius = float(rim.radius_r.mean())
    ptp = float(np.ptp(rim.height_r))
    return {"height_ptp": ptp, "height_rms": float(rim.height_r.std()), "tilt_deg": tilt,
            "splay": float(np.abs(rim.normal_r3 @ rim.axis_3).mean()), "radius": radius,
            "planar": bool(ptp < tol * radius)}


def _ripple_signal(rim: Rim) -> np.ndarray:
    """The rim's out-of-surface wobble: its (radius, height) deviations along their main direction.

    Modes 0 and 1 of both (a shift, a tilt) are removed first.
    """
    def detrend(s):
        out = s - s.mean()
        for f in (np.cos(rim.phi_r), np.sin(rim.phi_r)):
            out = out - f * (out @ f) / (f @ f)
        return out

    dev_r2 = np.column_stack([detrend(rim.radius_r), detrend(rim.height_r)])
    _, _, vt = np.linalg.svd(dev_r2, full_matrices=False)
    return dev_r2 @ vt[0]


def rim_spectrum(phi_r: np.ndarray, signal_r: np.ndarray, m_max: int | None = None) -> np.ndarray:
    """|c_m| for m = 0..m_max of a signal sampled around a closed curve (trapezoid in φ)."""
    phi_r = np.asarray(phi_r, dtype=float)
    s_r = np.asarray(signal_r, dtype=float)
    m_max = len(s_r) // 2 if m_max is None else int(m_max)
    dphi_r = 0.5 * (np.roll(phi_r, -1) - np.roll(phi_r, 1))
    dphi_r[0] = 0.5 * (phi_r[1] - phi_r[-1] + 2 * math.pi)
    dphi_r[-1] = 0.5 * (phi_r[0] + 2 * math.pi - phi_r[-2])
    m_m = np.arange(m_max + 1)
    c_m = (np.exp(-1j * np.outer(m_m, phi_r)) * (s_r * dphi_r)).sum(axis=1) / math.pi
    c_m[0] /= 2
    return np.abs(c_m)


def count_waves(phi_r: np.ndarray, signal_r: np.ndarray, threshold: float = RIPPLE_THRESHOLD,
                hysteresis: float = 0.3, smooth: int | None = None) -> int:
    """Number of waves of a signal around a closed curve, robust against noise.

    The signal (on angles ``phi_r`` covering one turn) is resampled evenly,
    stripped of modes 0 and 1 and of modes above ``smooth`` (default: a
    third of the samples, waves shorter than three points), and its sign
    changes are counted with a Schmitt trigger at ±``hysteresis``·√2·rms
    (for a pure cosine √2·rms is its amplitude; an rms level, unlike max|s|,
    is not raised by a few sharp folds); waves = changes / 2. Returns 0 when
    the amplitude max|s| is below ``threshold`` (same length unit as the
    signal).
    """
    phi_r = np.asarray(phi_r, dtype=float)
    s_r = np.asarray(signal_r, dtype=float)
    if phi_r.shape != s_r.shape or phi_r.ndim != 1 or len(phi_r) < 8:
        raise InputError(f"phi_r and signal_r must be 1-D of equal length ≥ 8, got shapes "
                         f"{phi_r.shape} and {s_r.shape}")
    if not 0 < hysteresis < 1:
        raise InputError(f"hysteresis must lie in (0, 1), got {hysteresis!r}")
    n = max(64, 2 * len(s_r))
    phi_u = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    s_u = np.interp(phi_u, np.mod(phi_r - phi_r[0], 2 * math.pi), s_r, period=2 * math.pi)
    c = np.fft.rfft(s_u)
    m_keep = len(s_r) // 3 if smooth is None else int(smooth)
    c[:2] = 0
    c[m_keep + 1:] = 0
    s_u = np.fft.irfft(c, n)
    if float(np.abs(s_u).max()) < threshold:
        return 0
    level = hysteresis * math.sqrt(2.0) * float(s_u.std())
    state_u = np.where(s_u > level, 1, np.where(s_u < -level, -1, 0))
    state_u = state_u[state_u != 0]
    changes = int(np.count_nonzero(state_u != np.roll(state_u, 1)))
    return changes // 2


def ripples(surface: Atoms | np.ndarray, threshold: float | None = None,
            hysteresis: float = 0.3) -> int:
    """The number of ripples around the rim of a relaxed cylinder (Fig. `trumpet`).

    ``surface`` is the cylinder's Atoms, its mid-surface grid (ny, nx, 3),
    or the rim alone as points (n_r, 3) ordered around the z axis. The
    counted signal is the rim's deviation in radius and height from a
    tilted circle, along the direction in which it deviates most (so waves
    out of a splayed, planar rim and out of a straight cylinder count
    alike); see :func:`count_waves`. ``threshold`` defaults to
    :data:`RIPPLE_THRESHOLD`·a.
    """
    if threshold is None:
        a = 1.0
        if isinstance(surface, Atoms):
            a = _cylinder_sheet(surface)[0].get("a", 1.0)
        threshold = RIPPLE_THRESHOLD * a
    rim = _rim_of(surface)
    return count_waves(rim.phi_r, _ripple_signal(rim), threshold=threshold,
                       hysteresis=hysteresis)


def _rim_of(surface: Atoms | np.ndarray) -> Rim:
    if isinstance(surface, Atoms):
        return rim_curve(surface)
    arr = np.asarray(surface, dtype=float)
    if arr.ndim == 2 and arr.shape[1] == 3 and len(arr) >= 8:
        center_3 = arr.mean(axis=0)
        axis_3 = np.array([0.0, 0.0, 1.0])
        phi_r, height_r, radius_r = _frame(arr, center_3, axis_3)
        return Rim(arr, np.tile(axis_3, (len(arr), 1)), center_3, axis_3, phi_r, height_r,
                   radius_r)
    if arr.ndim == 3:
        return rim_curve(arr)
    raise InputError(f"a rim is given as Atoms of a cylinder, a mid-surface grid (ny, nx, 3) "
                     f"or rim points (n_r ≥ 8, 3); got shape {arr.shape}")


def diagnose(atoms: Atoms, threshold: float | None = None) -> dict[str, Any]:
    """Everything this module measures on a relaxed cylinder, as plain numbers.

    ``bound`` is Eq. `G-B6` at y = 0, ``bound_mid`` at the mid-surface's rim
    row (the 2-layer mid-surface rim lies at y = a/(2√3)); ``ripples``, the
    ``dominant_mode`` of the rim signal (m ≥ 2) and its ``amplitude``
    (max |signal|), :func:`rim_planarity` and :class:`GaussBonnet`.
    """
    sheet, metric = _cylinder_sheet(atoms)
    a = sheet.get("a", 1.0)
    R_inf = sheet["nx"] * a / (2 * math.pi)
    _, y_j = mid_surface(atoms)
    rim = rim_curve(atoms)
    signal_r = _ripple_signal(rim)
    spec_m = rim_spectrum(rim.phi_r, signal_r, m_max=len(signal_r) // 3)
    threshold = RIPPLE_THRESHOLD * a if threshold is None else threshold
    return {
        "nx": sheet["nx"], "ny": sheet["ny"], "layers": sheet["layers"], "R_inf": R_inf,
        "metric": metric.todict(),
        "bound": gauss_bonnet_bound(metric, R_inf, y=0.0),
        "bound_mid": gauss_bonnet_bound(metric, R_inf, y=float(y_j[0])),
        "ripples": count_waves(rim.phi_r, signal_r, threshold=threshold),
        "dominant_mode": int(np.argmax(spec_m[2:]) + 2) if len(spec_m) > 2 else 0,
        "amplitude": float(np.abs(signal_r).max()),
        "rim_planarity": rim_planarity(rim),
        "gauss_bonnet": gauss_bonnet(atoms).todict(),
    }


# ---------------------------------------------------------------------------
# Relaxing a cylinder through its buckling
# ---------------------------------------------------------------------------
#: FIRE from the started cylinder to fmax 1e-3 (capped), LBFGS to finish the same fmax, then
#: LBFGS to 1e-4: the "deep" stage, along which a strongly buckled rim keeps coarsening.
STAGES = (("FIRE", 1e-3, 40_000), ("LBFGS", 1e-3, 20_000), ("LBFGS", 1e-4, 20_000))


@dataclass
class Buckling:
    """How a cylinder relaxed (:func:`buckle`): its stages, the onset of ripples, a history.

    ``stages`` holds each stage's :class:`~aseleaf.relax.RelaxResult` fields
    plus the rim at its end (ripples, dominant_mode, amplitude, rim_radius,
    height_ptp). ``history`` has one row per recorded frame: step (counted
    over all stages), stage index, optimizer, energy, fmax, ripples, amplitude
    (max |rim signal|, units of a), rim_radius. ``onset_step`` is the first recorded step
    with ripples and an amplitude of at least ``onset_amplitude`` (None if
    never), ``onset_ripples`` the count there: the waves the instability
    chose before they coarsen.
    """

    stages: list[dict[str, Any]]
    history: list[dict[str, Any]]
    onset_step: int | None
    onset_ripples: int
    wall_s: float

    @property
    def steps(self) -> int:
        return sum(s["steps"] for s in self.stages)

    def todict(self) -> dict[str, Any]:
        return {"stages": self.stages, "history": self.history, "onset_step": self.onset_step,
                "onset_ripples": self.onset_ripples, "wall_s": self.wall_s,
                "steps": self.steps}


def _rim_row(scratch: Atoms, a: float) -> dict[str, Any]:
    rim = rim_curve(scratch)
    signal_r = _ripple_signal(rim)
    spec_m = rim_spectrum(rim.phi_r, signal_r, m_max=len(signal_r) // 3)
    return {"ripples": count_waves(rim.phi_r, signal_r, threshold=RIPPLE_THRESHOLD * a),
            "dominant_mode": int(np.argmax(spec_m[2:]) + 2),
            "amplitude": float(np.abs(signal_r).max()),
            "rim_radius": float(rim.radius_r.mean()),
            "height_ptp": float(np.ptp(rim.height_r))}


def buckle(atoms: Atoms, stages=STAGES, trajectories=None, every: int = 100,
           onset_amplitude: float = 0.3) -> Buckling:
    """Relax a cylinder stage by stage and watch its rim (default :data:`STAGES`).

    ``stages`` is a sequence of (optimizer, fmax, steps); each starts where
    the last ended. Every ``every`` steps a frame is written and its rim
    measured; ``trajectories`` (one path per stage, or None for scratch
    files) keeps them, each loadable by :func:`aseleaf.load`. ``atoms`` is
    left at the end of the last stage.
    """
    import tempfile
    import time
    from pathlib import Path

    from ase.io import read

    from .relax import relax

    _cylinder_sheet(atoms)
    stages = [tuple(st) for st in stages]
    if not stages or any(len(st) != 3 for st in stages):
        raise InputError(f"stages must be (optimizer, fmax, steps) triples, got {stages!r}")
    if trajectories is not None and len(trajectories) != len(stages):
        raise InputError(f"give one trajectory per stage ({len(stages)}), got "
                         f"{len(trajectories)}")
    a = atoms.calc.parameters["sheet"].get("a", 1.0)
    t0 = time.perf_counter()
    done, history, offset = [], [], 0
    scratch = atoms.copy()
    scratch.calc = atoms.calc
    with tempfile.TemporaryDirectory(prefix="aseleaf-buckle-") as tmp:
        for k, (name, f, n) in enumerate(stages):
            path = Path(tmp) / f"stage{k}.traj" if trajectories is None else Path(trajectories[k])
            r = relax(atoms, fmax=f, steps=n, optimizer=name, trajectory=path,
                      traj_interval=every, progress=False)
            if r.interrupted:  # SIGINT/SIGTERM: do not go on to the next stage
                raise KeyboardInterrupt(f"stopped in stage {k} ({name}) at step {r.steps}")
            marks = list(range(0, r.steps + 1, every))
            if marks[-1] != r.steps:
                marks.append(r.steps)
            # a later stage starts where the one before ended: skip its first frame
            for m, frame in list(zip(marks, read(path, ":"), strict=True))[(1 if k else 0):]:
                scratch.positions = frame.positions
                row = _rim_row(scratch, a)
                history.append({"step": offset + m, "stage": k, "optimizer": name,
                                "energy": float(frame.get_potential_energy()),
                                "fmax": float(np.linalg.norm(frame.get_forces(), axis=1).max()),
                                "ripples": row["ripples"], "amplitude": row["amplitude"],
                                "rim_radius": row["rim_radius"]})
            offset += r.steps
            scratch.positions = atoms.positions
            done.append({**r.todict(), **_rim_row(scratch, a)})
    onset = next((h for h in history
                  if h["amplitude"] >= onset_amplitude * a and h["ripples"] > 0), None)
    return Buckling(stages=done, history=history,
                    onset_step=None if onset is None else onset["step"],
                    onset_ripples=0 if onset is None else onset["ripples"],
                    wall_s=time.perf_counter() - t0)
