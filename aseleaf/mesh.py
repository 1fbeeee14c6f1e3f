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
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from ase import Atoms
from numba import njit

from .errors import InputError

if TYPE_CHECKING:
    import trimesh

__all__ = ["FORMATS", "grid_shape", "height_modes", "faces", "boundary_edges", "vertices",
           "vertex_values",
           "atom_values", "colors", "color_range", "surface", "export", "self_intersections",
           "rest_distances", "contact_report"]

#: file suffix -> trimesh file type
FORMATS = {".glb": "glb", ".ply": "ply", ".stl": "stl", ".obj": "obj"}
COLOR_BY = ("energy", "height", "overlaps")


def _sheet(atoms: Atoms) -> dict[str, Any]:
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
    sheet = _sheet(atoms)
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
        per_atom_i3, shift_3 = atoms.get_array("material"), np.array([nx * _sheet(atoms).get(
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


def atom_values(atoms: Atoms, color_by: str | np.ndarray = "energy") -> np.ndarray:
    """Per-atom scalars (N,): ``"energy"`` (atoms.get_potential_energies(), 𝒦a³ per atom),
    ``"height"`` (z, or the radius for a cylinder), ``"overlaps"`` (1 for the atoms
    :func:`aseleaf.contact.overlaps` counts, else 0), the name of a per-atom array of
    ``atoms``, or an array of length N."""
    n = len(atoms)
    if isinstance(color_by, str):
        if color_by == "energy":
            return np.asarray(atoms.get_potential_energies(), dtype=float)
        if color_by == "height":
            if _sheet(atoms).get("geometry") == "cylinder":
                return np.hypot(atoms.positions[:, 0], atoms.positions[:, 1])
            return atoms.positions[:, 2].copy()
        if color_by == "overlaps":
            from .contact import overlapping

            return overlapping(atoms).astype(float)
        if color_by in atoms.arrays and atoms.arrays[color_by].shape == (n,):
            return np.asarray(atoms.arrays[color_by], dtype=float)
        scalars = sorted(k for k, v in atoms.arrays.items() if v.shape == (n,))
        raise InputError(f"color_by={color_by!r} is not known; use one of "
                         f"{', '.join(COLOR_BY + tuple(scalars))} or an array of {n} values")
    value_i = np.asarray(color_by, dtype=float)
    if value_i.shape != (n,):
        raise InputError(f"color_by array has shape {value_i.shape}; need one value per atom, "
                         f"shape ({n},)")
    return value_i


def vertex_values(atoms: Atoms, value_i: np.ndarray, layer: int | None = None) -> np.ndarray:
    """Per-atom scalars (N,) as per-vertex scalars (V,), matching :func:`vertices`."""
    _, _, _, unrolled, _ = grid_shape(atoms)
    v_kji = _grid(atoms, np.asarray(value_i, dtype=float))
    v_ji = v_kji.mean(axis=0) if layer is None else v_kji[layer]
    if unrolled:
        v_ji = np.concatenate([v_ji, v_ji[:, :1]], axis=1)
    return v_ji.ravel()


def colors(value_v: np.ndarray, vmin: float | None = None, vmax: float | None = None,
           cmap: str = "viridis") -> np.ndarray:
    """RGBA uint8 (V, 4) of ``value_v`` through matplotlib colormap ``cmap`` on [vmin, vmax]
    (default: the data's range)."""
    import matplotlib

    try:
        cm = matplotlib.colormaps[cmap]
    except KeyError:
        raise InputError(f"unknown colormap {cmap!r}; use a matplotlib colormap name such as "
                         "viridis, magma, coolwarm") from None
    lo, hi = color_range(value_v, vmin, vmax)
    t_v = np.clip((np.asarray(value_v, dtype=float) - lo) / (hi - lo), 0.0, 1.0)
    return np.round(cm(t_v) * 255).astype(np.uint8)


def color_range(value_v: np.ndarray, vmin: float | None = None,
                vmax: float | None = None) -> tuple[float, float]:
    """(vmin, vmax), each defaulting to the data's min or max; a width of zero is widened."""
    value_v = np.asarray(value_v, dtype=float)
    finite = value_v[np.isfinite(value_v)]
    try:
        lo = float(vmin) if vmin is not None else (float(finite.min()) if finite.size else 0.0)
        hi = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    except (TypeError, ValueError):
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
        raise InputError(f"colour range vmin={vmin!r}, vmax={vmax!r} must be numbers with "
                         "vmin ≤ vmax")
    if hi == lo:
        lo, hi = lo - 0.5 * max(abs(lo), 1e-12), hi + 0.5 * max(abs(hi), 1e-12)
    return lo, hi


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
    """
    import trimesh

    verts_v3, faces_f3, blocks = _arrays(atoms, closed)
    mesh = trimesh.Trimesh(verts_v3, faces_f3, process=False, validate=False)
    mesh.metadata.update(_sheet(atoms))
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
    it and renamed into place. Returns the path written.
    """
    from .io import AtomicPath, load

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


def contact_report(atoms: Atoms) -> dict[str, Any]:
    """How far a sheet passes through itself: its energy split into Eq. `energy2` and the
    self-contact term, :func:`aseleaf.contact.overlaps`, and :func:`self_intersections`,
    all and those of triangles more than 4 a apart at rest (``_far``)."""
    from .calculator import LeafCalculator
    from .contact import overlaps

    params = atoms.calc.todict()
    energy = float(atoms.get_potential_energy())
    e_contact = 0.0
    if params.get("contact") is not None:
        bare = atoms.copy()
        bare.calc = LeafCalculator(**{**params, "contact": None})
        e_contact = energy - float(bare.get_potential_energy())
    nx, ny, _, unrolled, cylinder = grid_shape(atoms)
    pairs_p3 = self_intersections(atoms, return_pairs=True)
    far = rest_distances(atoms, faces(nx, ny, unrolled, cylinder), pairs_p3) > 4.0
    return {"contact": params.get("contact"), "energy_energy2": energy - e_contact,
            "energy_contact": e_contact, "overlaps": overlaps(atoms),
            "self_intersections": len(pairs_p3), "self_intersections_far": int(far.sum())}


def self_intersections(atoms: Atoms, return_pairs: bool = False,
                       material_distance: float | None = None) -> int | np.ndarray:
    """Pairs of non-adjacent triangles of the mid-surface that intersect: their number,
    or the pairs (P, 3) = (face, face, image of the second across cell[0]).

    Non-adjacent: sharing no vertex (an x-periodic strip's column nx is column 0
    one period on, so triangles across the seam are adjacent too). A flat
    sheet has none; a sheet folded through itself has some. With
    ``material_distance`` only pairs whose centroids are farther apart at rest
    (:func:`rest_distances`) count: folds through each other, not the
    crumples of a few lattice spacings that Eq. `energy2` allows. The broad
    phase is a k-d tree of the triangles' centroids (scipy's cKDTree: a
    bounding-volume tree of the spheres about them, periodic images
    included), then their bounding boxes; the narrow phase an exact
    triangle–triangle test (:func:`_tri_tri`).
    """
    from scipy.spatial import cKDTree

    nx, ny, _, unrolled, cylinder = grid_shape(atoms)
    faces_f3 = faces(nx, ny, unrolled, cylinder)
    tri_f33 = np.ascontiguousarray(vertices(atoms)[faces_f3])
    ncol = nx + 1 if unrolled else nx
    base_f3 = (faces_f3 // ncol) * nx + (faces_f3 % ncol) % nx  # the vertex, seam identified
    off_f3 = (faces_f3 % ncol) // nx if unrolled else np.zeros_like(faces_f3)
    centroid_f3 = tri_f33.mean(axis=1)
    radius_f = np.linalg.norm(tri_f33 - centroid_f3[:, None], axis=2).max(axis=1)
    shift_3 = np.asarray(atoms.cell[0], dtype=float) if unrolled else np.zeros(3)
    nf = len(faces_f3)
    points = np.concatenate([centroid_f3, centroid_f3 + shift_3]) if unrolled else centroid_f3
    ab = cKDTree(points).query_pairs(2.0 * float(radius_f.max(initial=0.0)) + 1e-12,
                                     output_type="ndarray")
    hit_p3 = _intersecting(tri_f33, base_f3, off_f3, ab.astype(np.int64), nf, shift_3)
    if material_distance is not None:
        hit_p3 = hit_p3[rest_distances(atoms, faces_f3, hit_p3) > material_distance]
    return hit_p3 if return_pairs else len(hit_p3)


def rest_distances(atoms: Atoms, faces_f3: np.ndarray, pairs_p3: np.ndarray) -> np.ndarray:
    """Rest distances D = √(Δ·ḡ·Δ) between the material centroids of face pairs (f1, f2, s):
    Δ to the second's image s periods on (the nearest image on a cylinder), ḡ the mean of
    the metric at the two centroids (as :mod:`aseleaf.contact` measures atoms)."""
    from .metric import from_dict

    sheet = _sheet(atoms)
    L = int(sheet["nx"]) * float(sheet.get("a", 1.0))
    c_f3 = vertices(atoms, material=True)[faces_f3].mean(axis=1)
    cylinder = sheet.get("geometry") == "cylinder"
    x = c_f3[:, 0] % L if (cylinder or atoms.pbc[0]) else c_f3[:, 0]
    g = np.stack(np.broadcast_arrays(*from_dict(atoms.calc.parameters["metric"]).tensor(
        x, c_f3[:, 1])), axis=1)
    f1, f2, s = pairs_p3[:, 0], pairs_p3[:, 1], pairs_p3[:, 2]
    d = c_f3[f2] - c_f3[f1]
    d[:, 0] += s * L
    if cylinder:
        d[:, 0] -= L * np.round(d[:, 0] / L)
    gm = 0.5 * (g[f1] + g[f2])
    return np.sqrt(gm[:, 0] * d[:, 0] ** 2 + 2 * gm[:, 1] * d[:, 0] * d[:, 1]
                   + gm[:, 2] * d[:, 1] ** 2 + d[:, 2] ** 2)


@njit(cache=True)
def _intersecting(tri_f33, base_f3, off_f3, ab, nf, shift_3):  # pragma: no cover - numba
    """The pairs (f1, f2, s) of ``ab`` (indices into faces and faces + nf, moved by
    shift_3) that share no vertex, have overlapping boxes and intersect."""
    out = np.empty((len(ab), 3), dtype=np.int64)
    q = np.empty((3, 3))
    m = 0
    for p in range(len(ab)):
        if ab[p, 0] >= nf:  # both moved: a copy of a pair between the originals
            continue
        f1, s = ab[p, 0], 1 if ab[p, 1] >= nf else 0
        f2 = ab[p, 1] - s * nf
        shared = False
        for a in range(3):
            for b in range(3):
                if base_f3[f1, a] == base_f3[f2, b] and off_f3[f1, a] == off_f3[f2, b] + s:
                    shared = True
        if shared:
            continue
        apart = False
        for c in range(3):
            for a in range(3):
                q[a, c] = tri_f33[f2, a, c] + s * shift_3[c]
            lo = min(tri_f33[f1, 0, c], tri_f33[f1, 1, c], tri_f33[f1, 2, c])
            hi = max(tri_f33[f1, 0, c], tri_f33[f1, 1, c], tri_f33[f1, 2, c])
            if min(q[0, c], q[1, c], q[2, c]) > hi or max(q[0, c], q[1, c], q[2, c]) < lo:
                apart = True
        if not apart and _tri_tri(tri_f33[f1], q):
            out[m, 0], out[m, 1], out[m, 2] = f1, f2, s
            m += 1
    return out[:m].copy()


@njit(cache=True)
def _sub(a, b):  # pragma: no cover - numba
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


@njit(cache=True)
def _cross(u, v):  # pragma: no cover - numba
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


@njit(cache=True)
def _dot(u, v):  # pragma: no cover - numba
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


@njit(cache=True)
def _side(n, o, t, eps):  # pragma: no cover - numba
    """+1 / −1 if every corner of t is above / below the plane (n, o), else 0."""
    d0, d1, d2 = _dot(n, _sub(t[0], o)), _dot(n, _sub(t[1], o)), _dot(n, _sub(t[2], o))
    if d0 > eps and d1 > eps and d2 > eps:
        return 1
    if d0 < -eps and d1 < -eps and d2 < -eps:
        return -1
    if abs(d0) <= eps and abs(d1) <= eps and abs(d2) <= eps:
        return 2  # coplanar
    return 0


@njit(cache=True)
def _tri_tri(p, q):  # pragma: no cover - numba
    """Whether triangles p and q (3 × 3 corners) intersect, touching included.

    Not coplanar: some edge of one crosses the other (:func:`_segment_hits`),
    since the ends of their common segment lie on edges. Coplanar (within
    1e-12 of the size): a 2-D test in the plane, edges crossing or a corner inside.
    """
    n = _cross(_sub(p[1], p[0]), _sub(p[2], p[0]))
    m = _cross(_sub(q[1], q[0]), _sub(q[2], q[0]))
    scale = max(np.abs(p).max(), np.abs(q).max(), 1.0)
    eps = 1e-12 * scale * scale * scale
    side = _side(n, p[0], q, eps)
    if side == 1 or side == -1:
        return False
    if side == 2:
        return _coplanar(p, q, n)
    if abs(_side(m, q[0], p, eps)) == 1:
        return False
    for k in range(3):
        if _segment_hits(p[k], p[(k + 1) % 3], q) or _segment_hits(q[k], q[(k + 1) % 3], p):
            return True
    return False


@njit(cache=True)
def _segment_hits(a, b, t):  # pragma: no cover - numba
    """Whether segment a–b meets triangle t (Möller–Trumbore, ends and edges included)."""
    d = _sub(b, a)
    e1, e2 = _sub(t[1], t[0]), _sub(t[2], t[0])
    h = _cross(d, e2)
    det = _dot(e1, h)
    if abs(det) < 1e-300:
        return False
    s = _sub(a, t[0])
    u = _dot(s, h) / det
    if u < 0.0 or u > 1.0:
        return False
    qv = _cross(s, e1)
    v = _dot(d, qv) / det
    if v < 0.0 or u + v > 1.0:
        return False
    w = _dot(e2, qv) / det
    return 0.0 <= w <= 1.0


@njit(cache=True)
def _coplanar(p, q, n):  # pragma: no cover - numba
    """Coplanar triangles overlap: projected on the plane most nearly normal to n."""
    k = 0 if abs(n[0]) >= max(abs(n[1]), abs(n[2])) else (1 if abs(n[1]) >= abs(n[2]) else 2)
    i, j = (k + 1) % 3, (k + 2) % 3
    for a in range(3):
        for b in range(3):
            if _segments_cross(p[a, i], p[a, j], p[(a + 1) % 3, i], p[(a + 1) % 3, j],
                               q[b, i], q[b, j], q[(b + 1) % 3, i], q[(b + 1) % 3, j]):
                return True
    return _inside2(p[0, i], p[0, j], q, i, j) or _inside2(q[0, i], q[0, j], p, i, j)


@njit(cache=True)
def _cross2(ax, ay, bx, by, cx, cy):  # pragma: no cover - numba
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True)
def _segments_cross(ax, ay, bx, by, cx, cy, dx, dy):  # pragma: no cover - numba
    """Whether 2-D segments a–b and c–d meet (collinear overlaps aside)."""
    d1, d2 = _cross2(cx, cy, dx, dy, ax, ay), _cross2(cx, cy, dx, dy, bx, by)
    d3, d4 = _cross2(ax, ay, bx, by, cx, cy), _cross2(ax, ay, bx, by, dx, dy)
    return d1 * d2 <= 0.0 and d3 * d4 <= 0.0 and not (d1 == 0.0 and d2 == 0.0)


@njit(cache=True)
def _inside2(x, y, t, i, j):  # pragma: no cover - numba
    """Whether the 2-D point (x, y) lies in triangle t projected on axes i, j."""
    s0 = _cross2(t[0, i], t[0, j], t[1, i], t[1, j], x, y)
    s1 = _cross2(t[1, i], t[1, j], t[2, i], t[2, j], x, y)
    s2 = _cross2(t[2, i], t[2, j], t[0, i], t[0, j], x, y)
    return (s0 >= 0 and s1 >= 0 and s2 >= 0) or (s0 <= 0 and s1 <= 0 and s2 <= 0)
