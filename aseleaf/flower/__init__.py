"""Flowers: a sheet closed into a cylinder and the Gauss–Bonnet buckling criterion (Sec. II).

The subpackage's modules, and the names re-exported here:

* :mod:`aseleaf.flower.cylinder_grid` — the cylinder's mid-surface grid (ny, nx, 3),
  row 0 the rim, meshed by :func:`aseleaf.mesh.faces` (:func:`mid_surface`);
* :mod:`aseleaf.flower.gauss_bonnet` — the bound of Eq. `G-B6`, the axisymmetric
  profile, and both sides of Eq. `G-B` on the mesh (:func:`gauss_bonnet`);
* :mod:`aseleaf.flower.rim` — the rim about the fitted axis, its planarity, spectrum
  and ripples, and :func:`diagnose`;
* :mod:`aseleaf.flower.buckle` — relaxing a cylinder stage by stage while watching
  its rim (:func:`buckle`), and the onset of ripples (:func:`first_onset`).

``aseleaf.buckle``, ``aseleaf.rim``, ``aseleaf.gauss_bonnet`` and
``aseleaf.cylinder_grid`` still import, with a DeprecationWarning, for one release.
"""

from __future__ import annotations

from .buckle import ONSET_AMPLITUDE, STAGES, Buckling, buckle, first_onset
from .cylinder_grid import mid_surface
from .gauss_bonnet import (
    GaussBonnet,
    angle_sums,
    axisymmetric_profile,
    gauss_bonnet,
    gauss_bonnet_bound,
)
from .rim import (
    RIPPLE_THRESHOLD,
    Rim,
    count_waves,
    diagnose,
    rim_curve,
    rim_measures,
    rim_planarity,
    rim_spectrum,
    ripples,
)

__all__ = [
    "gauss_bonnet_bound",
    "axisymmetric_profile",
    "mid_surface",
    "angle_sums",
    "GaussBonnet",
    "gauss_bonnet",
    "RIPPLE_THRESHOLD",
    "Rim",
    "rim_curve",
    "rim_planarity",
    "count_waves",
    "rim_spectrum",
    "ripples",
    "rim_measures",
    "diagnose",
    "STAGES",
    "ONSET_AMPLITUDE",
    "Buckling",
    "buckle",
    "first_onset",
]
