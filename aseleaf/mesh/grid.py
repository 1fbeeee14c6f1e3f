"""The mesh's vertex grid and faces: the lattice's own triangles, one vertex per grid point.

Faces (:func:`faces`) are two triangles per column between rows j and j + 1,
counter-clockwise in material (x, y); vertices (:func:`vertices`) are the
layers' mean (the mid-surface) or one layer's atoms, with column 0 repeated
one period on for an x-periodic strip. Per-atom values map to the same
vertices (:func:`vertex_values`), and the rows' heights to their Fourier
modes (:func:`height_modes`). NumPy alone; the layout is told in
:mod:`aseleaf.mesh`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from ase import Atoms

from ..errors import InputError

__all__ = ["sheet_params", "grid_shape", "faces", "boundary_edges", "vertices", "vertex_values",
           "height_modes"]


def sheet_params(atoms: Atoms) -> dict[str, Any]:
    """The sheet parameters (nx, ny, layers, a, geometry, ...) of an aseleaf sheet's calculator."""
    calc = getattr(atoms, "calc", None)
    sheet = getattr(calc, "parameters", {}).get("sheet") if calc is not None else None
    if not sheet:
        raise InputError("a mesh needs an aseleaf sheet (Atoms from aseleaf.strip, cylinder "
                         "or load, whose calculator carries the sheet's nx, ny and layers)")
    return dict(sheet)


def grid_shape(atoms: Atoms) -> tuple[int, int, int, bool, bool]:
    """(nx, ny, layers, unrolled, closed_seam) of an aseleaf sheet.

    ``unrolled``: an x-periodic strip, meshed with the extra column nx;
    ``closed_seam``: a cylinder, column nx − 1 joined to column 0.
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
    """Faces (F, 3) of the lattice triangles on the vertex grid, vertex = j·ncol + i.

    ncol = nx + 1 when ``unrolled`` (column nx is column 0 one period on), else
    nx. Every face is counter-clockwise in material (x, y).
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
    """Directed edges (E, 2) used by exactly one face, in that face's orientation."""
    e_e2 = faces_f3[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    key_e2 = np.sort(e_e2, axis=1)
    _, inverse, counts = np.unique(key_e2, axis=0, return_inverse=True, return_counts=True)
    return e_e2[counts[inverse.ravel()] == 1]


def _grid(atoms: Atoms, per_atom_i: np.ndarray) -> np.ndarray:
    """Per-atom data (N, ...) reshaped to (layers, ny, nx, ...), ordered layer, row, column."""
    nx, ny, layers, _, _ = grid_shape(atoms)
    return np.asarray(per_atom_i).reshape((layers, ny, nx) + np.shape(per_atom_i)[1:])


def vertices(atoms: Atoms, layer: int | None = None, material: bool = False) -> np.ndarray:
    """Vertex positions (V, 3): the layers' mean (mid-surface) or one ``layer``'s atoms.

    ``material=True`` gives the material (flat, unstretched) coordinates of the
    same vertices instead, from ``atoms.get_array("material")``.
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
    """(y_j, amplitude_jm): Fourier amplitudes of the mid-surface rows' heights z.

    Row j of the mid-surface (material y_j) has heights z_ji along its nx
    columns; amplitude_jm is |rfft(z − mean)|·2/nx, so mode m is m waves per
    period and a pure A cos(2πmx/λ) gives A. The generations of Fig.
    `Membrane_setup` are these amplitudes against y.
    """
    nx, ny, _, _, _ = grid_shape(atoms)
    y_j = vertices(atoms, material=True)[:, 1].reshape(ny, nx + 1)[:, 0]
    z_ji = vertices(atoms)[:, 2].reshape(ny, nx + 1)[:, :nx]
    z_ji = z_ji - z_ji.mean(axis=1, keepdims=True)
    return y_j, np.abs(np.fft.rfft(z_ji, axis=1)) * 2 / nx



def vertex_values(atoms: Atoms, value_i: np.ndarray, layer: int | None = None) -> np.ndarray:
    """Per-atom scalars (N,) as per-vertex scalars (V,), matching :func:`vertices`."""
    _, _, _, unrolled, _ = grid_shape(atoms)
    v_kji = _grid(atoms, np.asarray(value_i, dtype=float))
    v_ji = v_kji.mean(axis=0) if layer is None else v_kji[layer]
    if unrolled:
        v_ji = np.concatenate([v_ji, v_ji[:, :1]], axis=1)
    return v_ji.ravel()
