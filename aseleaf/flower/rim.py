"""The rim of a flower (Sec. II, Fig. `trumpet`): its curve about the axis, planarity, ripples.

The rim is row 0 of a cylinder's mid-surface (:mod:`aseleaf.flower.cylinder_grid`),
ordered along material x. It is measured in the frame of the cylinder's
fitted axis: planar and splayed at the Gauss–Bonnet bound (Eq. `G-B6`,
equality in Eq. `G-B2`), rippled beyond it. :func:`rim_measures` is the one
set of rim numbers that :func:`diagnose` and :func:`aseleaf.flower.buckle.buckle`
report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ase import Atoms

from ..errors import InputError
from .cylinder_grid import as_grid, cylinder_radius, cylinder_sheet, grid_faces, mid_surface
from .gauss_bonnet import gauss_bonnet, gauss_bonnet_bound

__all__ = ["RIPPLE_THRESHOLD", "Rim", "rim_curve", "rim_planarity", "rim_spectrum",
           "count_waves", "ripples", "rim_measures", "diagnose"]

#: below this amplitude (in units of the lattice constant a) a rim has no ripples
RIPPLE_THRESHOLD = 0.05


@dataclass
class Rim:
    """The rim of the mid-surface in the frame of the cylinder's axis (arrays ``_r`` per rim point).

    ``center_3`` is the rim's centroid, ``axis_3`` the unit axis (pointing from
    the far end towards the rim); ``height_r`` the axial coordinate about the
    centroid, ``radius_r`` the distance from the axis, ``phi_r`` the angle
    about it (unwrapped, increasing along material x), ``normal_r3`` the
    surface's unit normals.

    Attributes
    ----------
    points_r3, normal_r3 : numpy.ndarray
        (n_r, 3) rim points and the surface's unit normals there.
    center_3, axis_3 : numpy.ndarray
        The rim's centroid and the unit axis.
    phi_r, height_r, radius_r : numpy.ndarray
        (n_r,) angle, axial coordinate and distance from the axis.
    """

    points_r3: np.ndarray
    normal_r3: np.ndarray
    center_3: np.ndarray
    axis_3: np.ndarray
    phi_r: np.ndarray
    height_r: np.ndarray
    radius_r: np.ndarray

    def basis_33(self) -> np.ndarray:
        """Columns e1, e2, e3 of the axis frame: e3 the axis, e1 towards rim point 0.

        ``(p_3 − center_3) @ basis_33`` are a point's coordinates in that frame,
        the last its height along the axis.
        """
        e3 = self.axis_3
        e1 = self.points_r3[0] - self.center_3
        e1 = e1 - (e1 @ e3) * e3
        e1 = e1 / np.linalg.norm(e1)
        return np.column_stack([e1, np.cross(e3, e1), e3])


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
    """(phi_r, height_r, radius_r) of points about the axis through ``center_3``."""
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


def _vertex_normals(vertices_v3: np.ndarray, faces_f3: np.ndarray) -> np.ndarray:
    """Area-weighted unit normals at the vertices."""
    cross_f3 = np.cross(vertices_v3[faces_f3[:, 1]] - vertices_v3[faces_f3[:, 0]],
                        vertices_v3[faces_f3[:, 2]] - vertices_v3[faces_f3[:, 0]])
    n_v3 = np.zeros_like(vertices_v3)
    for c in range(3):
        np.add.at(n_v3, faces_f3[:, c], cross_f3)
    return n_v3 / np.linalg.norm(n_v3, axis=1, keepdims=True)


def rim_curve(surface: Atoms | np.ndarray) -> Rim:
    """The rim (row 0 of the mid-surface, ordered along material x) about the fitted axis.

    Parameters
    ----------
    surface : ase.Atoms or numpy.ndarray
        A relaxed cylinder, or its mid-surface grid (ny, nx, 3), row 0 the rim.

    Returns
    -------
    Rim
    """
    grid_ji3 = as_grid(surface)
    ny, nx, _ = grid_ji3.shape
    normal_r3 = _vertex_normals(grid_ji3.reshape(-1, 3),
                                grid_faces(grid_ji3)).reshape(ny, nx, 3)[0]
    axis_3 = _axis(grid_ji3)
    center_3 = grid_ji3[0].mean(axis=0)
    phi_r, height_r, radius_r = _frame(grid_ji3[0], center_3, axis_3)
    return Rim(grid_ji3[0].copy(), normal_r3, center_3, axis_3, phi_r, height_r, radius_r)


def rim_planarity(surface: Atoms | np.ndarray | Rim, tol: float = 0.01) -> dict[str, Any]:
    """Whether the rim lies in one plane perpendicular to the axis (Fig. `trumpet` a).

    Returns ``height_ptp`` and ``height_rms`` (spread of the rim's axial
    coordinate), ``tilt_deg`` (angle between the normal of the rim's own
    best plane and the axis), ``splay`` (mean |n·axis| of the surface normal
    at the rim: 1 when the sheet at the rim lies in the plane perpendicular
    to the axis, the equality case of Eq. `G-B2`; 0 for a straight cylinder),
    ``radius`` (mean rim radius) and ``planar`` = height_ptp < tol·radius.

    Parameters
    ----------
    surface : ase.Atoms, numpy.ndarray or Rim
        A relaxed cylinder, its mid-surface grid, or its rim.
    tol : float
        ``planar`` tolerance, relative to the radius.

    Returns
    -------
    dict
        The measures above.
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
    def detrend(s_r):
        out_r = s_r - s_r.mean()
        for f_r in (np.cos(rim.phi_r), np.sin(rim.phi_r)):
            out_r = out_r - f_r * (out_r @ f_r) / (f_r @ f_r)
        return out_r

    dev_r2 = np.column_stack([detrend(rim.radius_r), detrend(rim.height_r)])
    _, _, vt = np.linalg.svd(dev_r2, full_matrices=False)
    return dev_r2 @ vt[0]


def rim_spectrum(phi_r: np.ndarray, signal_r: np.ndarray, m_max: int | None = None) -> np.ndarray:
    """|c_m| for m = 0..m_max of a signal sampled around a closed curve (trapezoid in φ).

    Parameters
    ----------
    phi_r : numpy.ndarray
        Increasing angles covering one turn (not necessarily evenly).
    signal_r : numpy.ndarray
        The signal at them.
    m_max : int, optional
        The largest mode; default half the samples.

    Returns
    -------
    numpy.ndarray
        (m_max + 1,) amplitudes: a cosine of amplitude A in mode m gives A at m.

    Examples
    --------
    >>> phi = np.linspace(0, 2 * np.pi, 64, endpoint=False)
    >>> print(rim_spectrum(phi, 0.5 * np.cos(5 * phi), m_max=6).round(6) + 0.0)
    [0.  0.  0.  0.  0.  0.5 0. ]
    """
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

    Parameters
    ----------
    phi_r, signal_r : numpy.ndarray
        The signal around one turn.
    threshold : float
        The smallest amplitude that counts.
    hysteresis : float
        The Schmitt trigger's level, in units of √2·rms.
    smooth : int, optional
        The highest mode kept.

    Returns
    -------
    int
        The number of waves.

    Examples
    --------
    >>> phi = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> count_waves(phi, np.cos(7 * phi) + 0.05 * np.sin(31 * phi))
    7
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


def _threshold(surface: Any, threshold: float | None) -> float:
    """``threshold``, or :data:`RIPPLE_THRESHOLD`·a (a of a cylinder's Atoms, else 1)."""
    if threshold is not None:
        return threshold
    a = cylinder_sheet(surface)[0].get("a", 1.0) if isinstance(surface, Atoms) else 1.0
    return RIPPLE_THRESHOLD * a


def _rim_of(surface: Atoms | np.ndarray | Rim) -> Rim:
    """The rim of Atoms, of a mid-surface grid or of rim points (n_r, 3) about the z axis."""
    if isinstance(surface, Rim):
        return surface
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

    Parameters
    ----------
    surface : ase.Atoms or numpy.ndarray
        As above.
    threshold : float, optional
        The smallest amplitude that counts.
    hysteresis : float
        As for :func:`count_waves`.

    Returns
    -------
    int
        The number of ripples.
    """
    threshold = _threshold(surface, threshold)
    rim = _rim_of(surface)
    return count_waves(rim.phi_r, _ripple_signal(rim), threshold=threshold,
                       hysteresis=hysteresis)


def rim_measures(surface: Atoms | np.ndarray | Rim,
                 threshold: float | None = None) -> dict[str, Any]:
    """The rim's ripples, dominant mode, amplitude, mean radius and height spread (Fig. `trumpet`).

    ``ripples`` as :func:`ripples`; ``dominant_mode`` the largest mode m ≥ 2
    of the ripple signal (:func:`rim_spectrum`, 0 if the rim is too coarse),
    ``amplitude`` its max |signal| (units of a), ``rim_radius`` the mean
    distance from the axis, ``height_ptp`` the spread of the axial coordinate.

    Parameters
    ----------
    surface : ase.Atoms, numpy.ndarray or Rim
        A relaxed cylinder, its mid-surface grid, or its rim.
    threshold : float, optional
        As for :func:`ripples`.

    Returns
    -------
    dict
        ``ripples``, ``dominant_mode``, ``amplitude``, ``rim_radius``, ``height_ptp``.
    """
    threshold = _threshold(surface, threshold)
    rim = _rim_of(surface)
    signal_r = _ripple_signal(rim)
    spec_m = rim_spectrum(rim.phi_r, signal_r, m_max=len(signal_r) // 3)
    return {"ripples": count_waves(rim.phi_r, signal_r, threshold=threshold),
            "dominant_mode": int(np.argmax(spec_m[2:]) + 2) if len(spec_m) > 2 else 0,
            "amplitude": float(np.abs(signal_r).max()),
            "rim_radius": float(rim.radius_r.mean()),
            "height_ptp": float(np.ptp(rim.height_r))}


def diagnose(atoms: Atoms, threshold: float | None = None) -> dict[str, Any]:
    """Everything measured on a relaxed cylinder, as plain numbers (Sec. II, Fig. `trumpet`).

    ``bound`` is Eq. `G-B6` at y = 0, ``bound_mid`` at the mid-surface's rim
    row (the 2-layer mid-surface rim lies at y = a/(2√3)); the
    :func:`rim_measures` (ripples, dominant_mode, amplitude, rim_radius,
    height_ptp), :func:`rim_planarity` and :class:`~aseleaf.flower.gauss_bonnet.GaussBonnet`.

    Parameters
    ----------
    atoms : ase.Atoms
        A relaxed cylinder of :func:`aseleaf.cylinder` or :func:`aseleaf.load`.
    threshold : float, optional
        As for :func:`ripples`.

    Returns
    -------
    dict
        Plain numbers, ready for JSON.
    """
    sheet, metric = cylinder_sheet(atoms)
    R_inf = cylinder_radius(sheet)
    grid_ji3, y_j = mid_surface(atoms)
    rim = rim_curve(grid_ji3)
    return {
        "nx": sheet["nx"], "ny": sheet["ny"], "layers": sheet["layers"], "R_inf": R_inf,
        "metric": metric.todict(),
        "bound": gauss_bonnet_bound(metric, R_inf, y=0.0),
        "bound_mid": gauss_bonnet_bound(metric, R_inf, y=float(y_j[0])),
        **rim_measures(rim, _threshold(atoms, threshold)),
        "rim_planarity": rim_planarity(rim),
        "gauss_bonnet": gauss_bonnet(atoms).todict(),
    }
