"""Triangle meshes of a sheet: its mid-surface, or both faces closed into a solid.

The mesh is triangulated from the lattice's own triangles (Sec. III): in
layer 0 the atoms of rows j and j+1 (row j offset by 0.5·(j mod 2) a in x)
form two triangles per column, counter-clockwise in material (x, y), so every
face normal points along material +z, from layer 0 towards the top layer.

Mid-surface. The layers of an hcp stack have the same index structure
(atom (i, j) of layer k sits at material (x_i + 0.5(j mod 2), y_j + (k mod 2)/√3,
z_k)), so a vertex is the mean of the atoms (i, j) of every layer: for two
layers the midpoint of the bond joining atom (i, j) of layer 0 to atom (i, j)
of layer 1. Its material point is (x_ij, y_j + a/(2√3), 0), on the material
mid-plane z = 0 at every vertex, edges included (no extrapolation needed),
and the mesh has the layer's own triangles. Per-vertex values (energies,
heights, any per-atom array) are averaged over the layers the same way.

Periodic x. A strip that is x-periodic (period λ = cell[0,0]) is unrolled
over one whole period: column 0 is repeated as an extra column nx, shifted
by cell[0] (positions are never wrapped: bonds across the boundary carry
their shift, see :mod:`aseleaf.lattice`), so the seam triangles are there,
unstretched, and copies translated by cell[0] tile without gaps. A cylinder
closes its seam instead: column nx − 1 is joined to column 0.

Counts (``nx``, ``ny`` of the sheet; p = 1 for an x-periodic strip, else 0;
c = 1 for a cylinder): the mid-surface has ny·(nx + p) vertices and
2(ny − 1)(nx − 1 + p + c) faces. ``closed=True`` doubles both (layer 0 and the
top layer) and adds two wall faces per boundary edge, 2(nx − 1 + p) + 2(ny − 1)
edges for a strip and 2·nx for a cylinder; the solid is watertight with
outward normals (positive volume).

trimesh is imported only by :func:`surface` and :func:`export`; the array
core (:func:`faces`, :func:`vertices`) needs numpy alone.

Self-intersection. :func:`self_intersections` counts the pairs of
non-adjacent mid-surface triangles that intersect (Eq. `energy2` alone lets
folds pass through each other; :mod:`aseleaf.contact` keeps them apart).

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
