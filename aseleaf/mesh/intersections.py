"""Self-intersections of a mesh: pairs of non-adjacent mid-surface triangles that intersect.

Eq. `energy2` alone lets folds pass through each other (:mod:`aseleaf.contact`
keeps them apart). :func:`self_intersections` finds the pairs: a k-d tree of
the triangles' centroids, then their boxes, then the exact test of
:mod:`aseleaf.mesh.triangles`; :func:`rest_distances` tells folds from
crumples by how far apart the triangles are at rest, and
:func:`contact_report` sums up how far a sheet passes through itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from ase import Atoms

from .grid import faces, grid_shape, sheet_params, vertices
from .triangles import intersecting

__all__ = ["contact_report", "self_intersections", "rest_distances"]


def contact_report(atoms: Atoms) -> dict[str, Any]:
    """How far a sheet passes through itself.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet with its LeafCalculator (with or without a contact
        term).

    Returns
    -------
    dict
        ``contact`` (the calculator's contact options, or None);
        ``energy_energy2`` and ``energy_contact``, the energy (𝒦a³) split into
        Eq. `energy2` and the self-contact term (0.0 without one, else the
        energy less that of a copy without contact); ``overlaps``
        (:func:`aseleaf.contact.overlaps`); ``self_intersections``, the number
        of intersecting triangle pairs (:func:`self_intersections`), and
        ``self_intersections_far``, those of triangles more than 4 a apart at
        rest (:func:`rest_distances`).

    Examples
    --------
    >>> import aseleaf
    >>> r = contact_report(aseleaf.strip(12, 4, "1"))
    >>> r["overlaps"], r["self_intersections"], r["self_intersections_far"]
    (0, 0, 0)
    """
    from ..calculator import LeafCalculator
    from ..contact import overlaps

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
    """Pairs of non-adjacent triangles of the mid-surface that intersect.

    Non-adjacent: sharing no vertex (an x-periodic strip's column nx is column 0
    one period on, so triangles across the seam are adjacent too). A flat
    sheet has none; a sheet folded through itself has some. With
    ``material_distance`` only pairs whose centroids are farther apart at rest
    (:func:`rest_distances`) count: folds through each other, not the
    crumples of a few lattice spacings that Eq. `energy2` allows. The broad
    phase is a k-d tree of the triangles' centroids (scipy's cKDTree: a
    bounding-volume tree of the spheres about them, periodic images
    included), then their bounding boxes; the narrow phase an exact
    triangle–triangle test (:func:`aseleaf.mesh.triangles.tri_tri`).

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet.
    return_pairs : bool, default False
        Return the pairs instead of their number.
    material_distance : float, optional
        Count only pairs whose centroids are farther apart than this at rest
        (units of a); default None, every pair.

    Returns
    -------
    int or numpy.ndarray
        The number of pairs, or (``return_pairs``) an int64 array (P, 3) of
        (face, face, s): two indices into :func:`aseleaf.mesh.faces` and the
        image s (0 or 1) of the second across ``cell[0]``.

    Examples
    --------
    >>> import aseleaf
    >>> self_intersections(aseleaf.strip(12, 4, "1"))
    0
    >>> self_intersections(aseleaf.strip(12, 4, "1"), return_pairs=True).shape
    (0, 3)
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
    hit_p3 = intersecting(tri_f33, base_f3, off_f3, ab.astype(np.int64), nf, shift_3)
    if material_distance is not None:
        hit_p3 = hit_p3[rest_distances(atoms, faces_f3, hit_p3) > material_distance]
    return hit_p3 if return_pairs else len(hit_p3)


def rest_distances(atoms: Atoms, faces_f3: np.ndarray, pairs_p3: np.ndarray) -> np.ndarray:
    """Rest distances between the material centroids of pairs of faces.

    D = √(Δ·ḡ·Δ) for a pair (f1, f2, s): Δ from the material centroid of f1 to
    that of f2's image s periods on (the nearest image on a cylinder), ḡ the
    mean of the imposed metric at the two centroids (as :mod:`aseleaf.contact`
    measures atoms).

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet (its calculator carries the metric).
    faces_f3 : numpy.ndarray
        Faces (F, 3) of :func:`aseleaf.mesh.faces` for this sheet.
    pairs_p3 : numpy.ndarray
        Integer pairs (P, 3) of (face, face, image), as from
        :func:`self_intersections`.

    Returns
    -------
    numpy.ndarray
        Float array (P,) of distances, in units of a.

    Examples
    --------
    >>> import aseleaf, numpy as np
    >>> from aseleaf.mesh import faces
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> rest_distances(atoms, faces(12, 4), np.array([[0, 2, 0]]))
    array([1.])
    """
    from ..metric import from_dict

    sheet = sheet_params(atoms)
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
