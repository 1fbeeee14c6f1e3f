"""Overlaps: the atoms of a sheet that pass through a part of it far away at rest.

:func:`overlaps` counts the atoms within 0.5 a of an atom more than 4 a away
at rest (half of the contact radius r_c = a; the exclusion m = 4 a of
:mod:`aseleaf.contact`), found by :func:`aseleaf.contact.far_pairs`; a sheet
of Eq. `energy2` alone can have many, one with the contact term few or none.
"""

from __future__ import annotations

import numpy as np
from ase import Atoms

from ..errors import InputError
from ..lattice import SheetSpec
from .options import resolve
from .search import far_pairs
from .term import Contact

__all__ = ["overlaps", "overlapping"]



def overlaps(atoms: Atoms, distance: float = 0.5, material_distance: float = 4.0) -> int:
    """The number of atoms within ``distance`` of an atom more than ``material_distance`` away
    at rest (the rest distance D of :mod:`aseleaf.contact.search`, the material distance where
    g = 1).

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet (its LeafCalculator carries the sheet and metric).
    distance : float, default 0.5
        The distance in space (units of a) within which an atom overlaps.
    material_distance : float, default 4.0
        The rest distance (units of a) beyond which a neighbour counts.

    Returns
    -------
    int
        The number of atoms :func:`overlapping` marks.

    Raises
    ------
    aseleaf.errors.InputError
        If ``atoms`` is not an aseleaf sheet or a distance is not positive.

    Examples
    --------
    >>> import aseleaf
    >>> overlaps(aseleaf.strip(12, 4, "1"))
    0
    """
    return int(overlapping(atoms, distance, material_distance).sum())


def overlapping(atoms: Atoms, distance: float = 0.5,
                material_distance: float = 4.0) -> np.ndarray:
    """Which atoms overlap: those :func:`overlaps` counts.

    An atom overlaps when it is within ``distance`` in space of an atom more
    than ``material_distance`` from it at rest (pairs found by
    :func:`aseleaf.contact.far_pairs`).

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet of N atoms.
    distance : float, default 0.5
        The distance in space, units of a.
    material_distance : float, default 4.0
        The rest distance, units of a.

    Returns
    -------
    numpy.ndarray
        bool (N,), True for the atoms of the far pairs found.

    Raises
    ------
    aseleaf.errors.InputError
        As :func:`overlaps`.

    Examples
    --------
    >>> import aseleaf
    >>> overlapping(aseleaf.strip(12, 4, "1")).shape
    (96,)
    """
    params = getattr(getattr(atoms, "calc", None), "parameters", None) or {}
    if "sheet" not in params or "metric" not in params:
        raise InputError("overlaps() needs an aseleaf sheet (Atoms from aseleaf.strip, "
                         "cylinder or load)")
    for name, v in (("distance", distance), ("material_distance", material_distance)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
            raise InputError(f"{name} must be a positive number, got {v!r}")
    spec = SheetSpec(**params["sheet"])
    model = Contact(spec, params["metric"], resolve(True, spec.a))
    pos = np.ascontiguousarray(atoms.positions, dtype=np.float64)
    cellx = np.array(atoms.cell[0], dtype=np.float64) if atoms.pbc[0] else np.zeros(3)
    i_p, j_p, _ = far_pairs(model, pos, cellx, float(distance), float(material_distance))
    mask_i = np.zeros(len(atoms), dtype=bool)
    mask_i[i_p] = True
    mask_i[j_p] = True
    return mask_i
