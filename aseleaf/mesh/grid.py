"""The mesh's vertex grid and faces: the lattice's own triangles, one vertex per grid point.

:func:`grid_shape`, :func:`faces`, :func:`vertices`, :func:`vertex_values`
(per-atom values on the same vertices) and :func:`height_modes` (the rows'
heights as Fourier modes), in NumPy alone (trimesh is imported by
:mod:`aseleaf.mesh.files` only).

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
"""

from __future__ import annotations

from typing import Any

import numpy as np
from ase import Atoms

from ..errors import InputError

__all__ = ["sheet_params", "grid_shape", "faces", "boundary_edges", "vertices", "vertex_values",
           "height_modes"]


def sheet_params(atoms: Atoms) -> dict[str, Any]:
    """The sheet parameters of an aseleaf sheet, from its calculator.

    Parameters
    ----------
    atoms : ase.Atoms
        Atoms from :func:`aseleaf.strip`, :func:`aseleaf.cylinder` or
        :func:`aseleaf.load`, with a LeafCalculator attached.

    Returns
    -------
    dict
        A copy of ``atoms.calc.parameters["sheet"]``: nx, ny, layers, geometry,
        period, origin, a (the lattice spacing).

    Raises
    ------
    aseleaf.errors.InputError
        If ``atoms`` has no calculator carrying sheet parameters.

    Examples
    --------
    >>> import aseleaf
    >>> p = sheet_params(aseleaf.strip(12, 4, "1"))
    >>> p["nx"], p["ny"], p["layers"], p["geometry"]
    (12, 4, 2, 'strip')
    """
    calc = getattr(atoms, "calc", None)
    sheet = getattr(calc, "parameters", {}).get("sheet") if calc is not None else None
    if not sheet:
        raise InputError("a mesh needs an aseleaf sheet (Atoms from aseleaf.strip, cylinder "
                         "or load, whose calculator carries the sheet's nx, ny and layers)")
    return dict(sheet)


def grid_shape(atoms: Atoms) -> tuple[int, int, int, bool, bool]:
    """The grid of an aseleaf sheet: its counts and how its x direction is meshed.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet (see :func:`sheet_params`).

    Returns
    -------
    tuple
        (nx, ny, layers, unrolled, closed_seam): ints nx, ny, layers; bool
        ``unrolled``, an x-periodic strip, meshed with the extra column nx;
        bool ``closed_seam``, a cylinder, column nx − 1 joined to column 0.

    Raises
    ------
    aseleaf.errors.InputError
        If ``atoms`` is not an aseleaf sheet or has not nx·ny·layers atoms.

    Examples
    --------
    >>> import aseleaf
    >>> grid_shape(aseleaf.strip(12, 4, "1"))
    (12, 4, 2, False, False)
    >>> grid_shape(aseleaf.strip(12, 4, "1", period=12.0))
    (12, 4, 2, True, False)
    """
    sheet = sheet_params(atoms)
    nx, ny, layers = int(sheet["nx"]), int(sheet["ny"]), int(sheet.get("layers", 2))
    if len(atoms) != nx * ny * layers:
        raise InputError(f"the sheet has nx·ny·layers = {nx}·{ny}·{layers} = {nx * ny * layers} "
                         f"atoms but the Atoms object has {len(atoms)}")
    cylinder = sheet.get("geometry", "strip") == "cylinder"
    unrolled = not cylinder and bool(atoms.pbc[0])
    return nx, ny, layers, unrolled, cylinder


def faces(nx: int, ny: int, unrolled: bool = False, closed_seam: bool = False) -> np.ndarray:
    """Faces of the lattice triangles on the vertex grid, vertex = j·ncol + i.

    Parameters
    ----------
    nx, ny : int
        Columns and rows of the sheet.
    unrolled : bool, default False
        An x-periodic strip: ncol = nx + 1 (column nx is column 0 one period
        on), and the seam triangles are included; else ncol = nx.
    closed_seam : bool, default False
        A cylinder: column nx − 1 is joined to column 0.

    Returns
    -------
    numpy.ndarray
        int64 array (F, 3) of vertex indices, F = 2(ny − 1)(nx − 1 + p + c)
        (see the module docstring); every face is counter-clockwise in
        material (x, y).

    Examples
    --------
    >>> faces(3, 2)
    array([[0, 1, 3],
           [1, 4, 3],
           [1, 2, 4],
           [2, 5, 4]])
    >>> faces(12, 4, unrolled=True).shape
    (72, 3)
    """
    ncol = nx + 1 if unrolled else nx
    ni = nx if (unrolled or closed_seam) else nx - 1
    i = np.arange(ni)
    ip = (i + 1) % ncol if closed_seam else i + 1
    out = []
    for j in range(ny - 1):
        lo, hi = j * ncol, (j + 1) * ncol
        if j % 2 == 0:   # row j+1 sits half a spacing to the right
            up = np.column_stack([lo + i, lo + ip, hi + i])
            down = np.column_stack([lo + ip, hi + ip, hi + i])
        else:            # row j sits half a spacing to the right
            up = np.column_stack([lo + i, lo + ip, hi + ip])
            down = np.column_stack([lo + i, hi + ip, hi + i])
        out.append(np.stack([up, down], axis=1).reshape(-1, 3))
    return np.concatenate(out).astype(np.int64) if out else np.empty((0, 3), np.int64)


def boundary_edges(faces_f3: np.ndarray) -> np.ndarray:
    """The boundary of a triangle mesh: the edges used by exactly one face.

    Parameters
    ----------
    faces_f3 : numpy.ndarray
        Integer faces (F, 3), as from :func:`faces`.

    Returns
    -------
    numpy.ndarray
        Directed edges (E, 2), each in the orientation of the face using it.

    Examples
    --------
    >>> len(boundary_edges(faces(3, 2)))
    6
    """
    e_e2 = faces_f3[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    key_e2 = np.sort(e_e2, axis=1)
    _, inverse, counts = np.unique(key_e2, axis=0, return_inverse=True, return_counts=True)
    return e_e2[counts[inverse.ravel()] == 1]


def _grid(atoms: Atoms, per_atom_i: np.ndarray) -> np.ndarray:
    """Per-atom data (N, ...) reshaped to (layers, ny, nx, ...), ordered layer, row, column."""
    nx, ny, layers, _, _ = grid_shape(atoms)
    return np.asarray(per_atom_i).reshape((layers, ny, nx) + np.shape(per_atom_i)[1:])


def vertices(atoms: Atoms, layer: int | None = None, material: bool = False) -> np.ndarray:
    """Vertex positions: the layers' mean (the mid-surface) or one layer's atoms.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet (see :func:`grid_shape`).
    layer : int, optional
        The layer (0..layers − 1, negative counts from the top) whose atoms are
        the vertices; default None, the mean over the layers.
    material : bool, default False
        Give the material (flat, unstretched) coordinates of the same vertices
        instead, from ``atoms.get_array("material")``.

    Returns
    -------
    numpy.ndarray
        Float array (V, 3) in units of a, row-major (vertex j·ncol + i);
        V = ny·(nx + 1) for an x-periodic strip (column nx is column 0
        shifted by one period), else ny·nx.

    Raises
    ------
    aseleaf.errors.InputError
        If ``layer`` is not an integer in range, or ``atoms`` not a sheet.

    Examples
    --------
    >>> import aseleaf
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> vertices(atoms).shape, vertices(atoms, layer=0).shape
    ((48, 3), (48, 3))
    >>> vertices(aseleaf.strip(12, 4, "1", period=12.0)).shape
    (52, 3)
    """
    nx, ny, layers, unrolled, _ = grid_shape(atoms)
    if material:
        per_atom_i3, shift_3 = atoms.get_array("material"), np.array([nx * sheet_params(atoms).get(
            "a", 1.0), 0.0, 0.0])
    else:
        per_atom_i3, shift_3 = atoms.positions, np.asarray(atoms.cell[0])
    pos_kji3 = _grid(atoms, per_atom_i3)
    if layer is None:
        pos_ji3 = pos_kji3.mean(axis=0)
    else:
        if not (isinstance(layer, int | np.integer) and -layers <= layer < layers):
            raise InputError(f"layer must be an integer in 0..{layers - 1}, got {layer!r}")
        pos_ji3 = pos_kji3[layer]
    if unrolled:  # column nx: column 0 one period on
        pos_ji3 = np.concatenate([pos_ji3, pos_ji3[:, :1] + shift_3], axis=1)
    return pos_ji3.reshape(-1, 3)


def height_modes(atoms: Atoms) -> tuple[np.ndarray, np.ndarray]:
    """Fourier amplitudes of the heights z of the mid-surface's rows.

    Row j of the mid-surface (material y_j) has heights z_ji along its nx
    columns; amplitude_jm is ``|rfft(z − mean)|·2/nx``, so mode m is m waves
    per period and a pure A cos(2πmx/λ) gives A. The generations of Fig.
    `Membrane_setup` are these amplitudes against y.

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic aseleaf strip (``period`` set; the rows are read from
        the unrolled grid of :func:`vertices`).

    Returns
    -------
    y_j : numpy.ndarray
        Material y (ny,) of the rows, in units of a.
    amplitude_jm : numpy.ndarray
        Amplitudes (ny, nx // 2 + 1), in units of a; column m is m waves per
        period.

    Examples
    --------
    >>> import aseleaf
    >>> y_j, amplitude_jm = height_modes(aseleaf.strip(12, 4, "1", period=12.0))
    >>> y_j.shape, amplitude_jm.shape
    ((4,), (4, 7))
    >>> float(abs(amplitude_jm).max())
    0.0
    """
    nx, ny, _, _, _ = grid_shape(atoms)
    y_j = vertices(atoms, material=True)[:, 1].reshape(ny, nx + 1)[:, 0]
    z_ji = vertices(atoms)[:, 2].reshape(ny, nx + 1)[:, :nx]
    z_ji = z_ji - z_ji.mean(axis=1, keepdims=True)
    return y_j, np.abs(np.fft.rfft(z_ji, axis=1)) * 2 / nx



def vertex_values(atoms: Atoms, value_i: np.ndarray, layer: int | None = None) -> np.ndarray:
    """Per-atom scalars as per-vertex scalars, matching :func:`vertices`.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet of N atoms.
    value_i : array_like
        One value per atom, shape (N,).
    layer : int, optional
        Take that layer's values; default None, the mean over the layers.

    Returns
    -------
    numpy.ndarray
        Float array (V,), in the vertex order of :func:`vertices` (column nx
        repeats column 0 for an x-periodic strip).

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> vertex_values(atoms, np.arange(96.0))[:3]
    array([24., 25., 26.])
    """
    _, _, _, unrolled, _ = grid_shape(atoms)
    v_kji = _grid(atoms, np.asarray(value_i, dtype=float))
    v_ji = v_kji.mean(axis=0) if layer is None else v_kji[layer]
    if unrolled:
        v_ji = np.concatenate([v_ji, v_ji[:, :1]], axis=1)
    return v_ji.ravel()
