"""Meshes as trimesh surfaces and files: the mid-surface or the closed solid, coloured, written.

:func:`surface` builds a :class:`trimesh.Trimesh` of the grid of
:mod:`aseleaf.mesh.grid` (``closed=True``: layer 0 and the top layer joined by
walls into a watertight solid); :func:`export` writes one as .glb, .ply, .stl
or .obj. trimesh is imported only here, and only when called.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from ase import Atoms

from ..errors import InputError
from .coloring import atom_values, color_range, colors
from .grid import boundary_edges, faces, grid_shape, sheet_params, vertex_values, vertices

if TYPE_CHECKING:
    import trimesh

__all__ = ["FORMATS", "Z_UP_TO_Y_UP", "surface", "export"]

#: file suffix -> trimesh file type
FORMATS = {".glb": "glb", ".ply": "ply", ".stl": "stl", ".obj": "obj"}


def _arrays(atoms: Atoms, closed: bool) -> tuple[np.ndarray, np.ndarray, list[int | None]]:
    """(vertices_v3, faces_f3, layer of each vertex block) of the open or closed mesh."""
    nx, ny, layers, unrolled, cylinder = grid_shape(atoms)
    faces_f3 = faces(nx, ny, unrolled, cylinder)
    if not closed:
        return vertices(atoms), faces_f3, [None]
    bottom_v3, top_v3 = vertices(atoms, 0), vertices(atoms, layers - 1)
    nv = len(bottom_v3)
    edge_e2 = boundary_edges(faces_f3)
    a, b = edge_e2[:, 0], edge_e2[:, 1]
    # the top face keeps the lattice's orientation (+z); the bottom face is reversed, and
    # each boundary edge a→b of the top face gets the wall (b_t, a_t, a_b), (b_t, a_b, b_b)
    wall_f3 = np.concatenate([np.column_stack([nv + b, nv + a, a]),
                              np.column_stack([nv + b, a, b])])
    all_f3 = np.concatenate([faces_f3[:, ::-1], faces_f3 + nv, wall_f3])
    return np.concatenate([bottom_v3, top_v3]), all_f3, [0, layers - 1]


def surface(atoms: Atoms, closed: bool = False, color_by: str | np.ndarray | None = "energy",
            vmin: float | None = None, vmax: float | None = None,
            cmap: str = "viridis") -> trimesh.Trimesh:
    """The sheet as a :class:`trimesh.Trimesh` (see the module docstring for the layout).

    ``closed=False``: the mid-surface, normals along material +z. ``closed=True``:
    layer 0 and the top layer joined by walls at every edge into one watertight
    solid with outward normals. ``color_by`` sets per-vertex colours
    (:func:`atom_values`: "energy", "height", an atoms array name or a per-atom
    array; None for none) through ``cmap`` on [vmin, vmax]; the values are kept in
    ``mesh.vertex_attributes["value"]`` and the range in ``mesh.metadata``.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet.
    closed : bool, default False
        The watertight solid of layer 0 and the top layer instead of the
        mid-surface.
    color_by : str, numpy.ndarray or None, default "energy"
        What the vertices are coloured by (:func:`aseleaf.mesh.atom_values`);
        None for no colours.
    vmin, vmax : float, optional
        The colour range (:func:`aseleaf.mesh.color_range`), default the data's.
    cmap : str, default "viridis"
        A matplotlib colormap name.

    Returns
    -------
    trimesh.Trimesh
        Vertices in units of a; ``metadata`` holds the sheet parameters (and,
        when coloured, color_by, vmin, vmax, cmap).

    Raises
    ------
    aseleaf.errors.InputError
        If ``atoms`` is not an aseleaf sheet, or ``color_by``, the range or
        ``cmap`` is not valid.

    Examples
    --------
    >>> import aseleaf
    >>> mesh = surface(aseleaf.strip(12, 4, "1"), color_by="height")
    >>> mesh.vertices.shape, mesh.faces.shape
    ((48, 3), (66, 3))
    >>> surface(aseleaf.strip(12, 4, "1"), closed=True, color_by=None).is_watertight
    True
    """
    import trimesh

    verts_v3, faces_f3, blocks = _arrays(atoms, closed)
    mesh = trimesh.Trimesh(verts_v3, faces_f3, process=False, validate=False)
    mesh.metadata.update(sheet_params(atoms))
    if closed and mesh.volume < 0:  # a mirrored (left-handed) embedding: keep normals outward
        mesh.invert()
    if color_by is not None:
        value_i = atom_values(atoms, color_by)
        value_v = np.concatenate([vertex_values(atoms, value_i, k) for k in blocks])
        lo, hi = color_range(value_v, vmin, vmax)
        mesh.visual = trimesh.visual.ColorVisuals(mesh, vertex_colors=colors(value_v, lo, hi,
                                                                             cmap))
        mesh.vertex_attributes["value"] = value_v
        mesh.metadata.update(color_by=color_by if isinstance(color_by, str) else "array",
                             vmin=lo, vmax=hi, cmap=cmap)
    return mesh


#: a rotation by −90° about x: the Atoms' z-up frame to glTF's y-up one, (x, y, z) → (x, z, −y)
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])


def export(source: str | Path | Atoms, out_path: str | Path, closed: bool = False,
           color_by: str | np.ndarray | None = "energy", vmin: float | None = None,
           vmax: float | None = None, cmap: str = "viridis", index: int = -1) -> Path:
    """Write the mesh of a trajectory frame (``index``, default the last) or of Atoms.

    The format follows the suffix of ``out_path``: .glb, .ply, .stl or .obj
    (STL carries no colours). glTF is y-up, so a .glb is written with the
    sheet's z (its height) along +y, (x, y, z) → (x, z, −y), as Blender's glTF
    exporter does (:data:`Z_UP_TO_Y_UP`); the other formats keep the
    coordinates of the Atoms. The file is written to a temporary file beside
    it and renamed into place.

    Parameters
    ----------
    source : str, pathlib.Path or ase.Atoms
        A trajectory (or any file :func:`aseleaf.load` reads) or an aseleaf sheet.
    out_path : str or pathlib.Path
        The file to write; its suffix (.glb, .ply, .stl, .obj) sets the format.
    closed, color_by, vmin, vmax, cmap
        As for :func:`surface`.
    index : int, default -1
        The frame of ``source`` when it is a file.

    Returns
    -------
    pathlib.Path
        ``out_path``, the path written.

    Raises
    ------
    aseleaf.errors.InputError
        If the suffix is not one of :data:`FORMATS`, or as :func:`surface`.

    Examples
    --------
    >>> import aseleaf, tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = export(aseleaf.strip(12, 4, "1"), pathlib.Path(tmp) / "sheet.ply")
    ...     print(out.name, out.stat().st_size > 0)
    sheet.ply True
    """
    from ..io import AtomicPath, load

    out_path = Path(out_path)
    suffix = out_path.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(f"cannot write a mesh to {str(out_path)!r}: unknown suffix "
                         f"{out_path.suffix or '(none)'!r}; valid suffixes are "
                         f"{', '.join(FORMATS)}")
    atoms = source if isinstance(source, Atoms) else load(source, index)
    mesh = surface(atoms, closed=closed, color_by=color_by, vmin=vmin, vmax=vmax, cmap=cmap)
    if suffix == ".glb":
        mesh.apply_transform(Z_UP_TO_Y_UP)
    with AtomicPath(out_path) as tmp:
        data = mesh.export(file_type=FORMATS[suffix])
        tmp.write_bytes(data if isinstance(data, bytes) else data.encode())
    return out_path
