"""Triangle meshes of a sheet: its mid-surface, or both faces closed into a solid.

The mesh has the lattice's own triangles (Sec. III); the layout (mid-surface
vertices, an x-periodic strip unrolled over one period, a cylinder's closed
seam, the counts) is told in :mod:`aseleaf.mesh.grid`.

The subpackage's modules, whose public names are all re-exported here:

* :mod:`aseleaf.mesh.grid` — the vertex grid and faces (:func:`grid_shape`,
  :func:`faces`, :func:`vertices`, :func:`vertex_values`, :func:`height_modes`);
* :mod:`aseleaf.mesh.coloring` — what a mesh is coloured by (:func:`atom_values`,
  :func:`colors`, :func:`color_range`);
* :mod:`aseleaf.mesh.files` — trimesh surfaces and mesh files (:func:`surface`,
  :func:`export`);
* :mod:`aseleaf.mesh.intersections` — :func:`self_intersections`,
  :func:`rest_distances`, :func:`contact_report`;
* :mod:`aseleaf.mesh.triangles` — the exact triangle–triangle test, in Numba.

The old module's private names (``_arrays``, ``_sheet``, ...) still resolve,
with a DeprecationWarning, for one release.
"""

import importlib as _importlib
import warnings as _warnings

from .coloring import COLOR_BY, atom_values, color_range, colors
from .files import FORMATS, Z_UP_TO_Y_UP, export, surface
from .grid import boundary_edges, faces, grid_shape, height_modes, vertex_values, vertices
from .intersections import contact_report, rest_distances, self_intersections

__all__ = ["FORMATS", "grid_shape", "height_modes", "faces", "boundary_edges", "vertices",
           "vertex_values", "atom_values", "colors", "color_range", "surface", "export",
           "self_intersections", "rest_distances", "contact_report", "COLOR_BY", "Z_UP_TO_Y_UP"]

#: the old module's private names -> (their module now, their name there)
_MOVED = {"_sheet": ("grid", "sheet_params"), "_grid": ("grid", "_grid"),
          "_arrays": ("files", "_arrays"), "_intersecting": ("triangles", "intersecting"),
          "_tri_tri": ("triangles", "tri_tri"),
          **{n: ("triangles", n) for n in ("_sub", "_cross", "_dot", "_side", "_segment_hits",
                                           "_coplanar", "_cross2", "_segments_cross",
                                           "_inside2")}}


def __getattr__(name: str):
    if name not in _MOVED:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, new = _MOVED[name]
    _warnings.warn(f"aseleaf.mesh.{name} moved to aseleaf.mesh.{module}.{new}; import it from "
                   "there", DeprecationWarning, stacklevel=2)
    return getattr(_importlib.import_module(f"{__name__}.{module}"), new)
