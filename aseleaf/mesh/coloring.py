"""Colours of a mesh: per-atom values (energy, height, overlaps, any array) through a colormap.

:func:`atom_values` picks the per-atom scalars a mesh is coloured by,
:func:`colors` maps per-vertex values to RGBA on a range (:func:`color_range`).
"""

from __future__ import annotations

import math

import numpy as np
from ase import Atoms

from ..errors import InputError
from .grid import sheet_params

__all__ = ["COLOR_BY", "atom_values", "colors", "color_range"]

COLOR_BY = ("energy", "height", "overlaps")


def atom_values(atoms: Atoms, color_by: str | np.ndarray = "energy") -> np.ndarray:
    """The per-atom scalars (N,) a mesh is coloured by.

    Parameters
    ----------
    atoms : ase.Atoms
        An aseleaf sheet of N atoms (its calculator is used for ``"energy"``).
    color_by : str or numpy.ndarray, default "energy"
        ``"energy"`` (``atoms.get_potential_energies()``, 𝒦a³ per atom, Eq.
        `energy2`), ``"height"`` (z in units of a, or the radius
        ``hypot(x, y)`` for a cylinder), ``"overlaps"`` (1.0 for the atoms
        :func:`aseleaf.contact.overlapping` marks, else 0.0), the name of a
        per-atom array of ``atoms`` of shape (N,), or an array of N values.

    Returns
    -------
    numpy.ndarray
        Float array of shape (N,), a copy for ``"height"``.

    Raises
    ------
    aseleaf.errors.InputError
        If ``color_by`` is an unknown name or an array not of shape (N,).

    Examples
    --------
    >>> import aseleaf
    >>> atoms = aseleaf.strip(12, 4, "1")
    >>> atom_values(atoms, "height").shape
    (96,)
    """
    n = len(atoms)
    if isinstance(color_by, str):
        if color_by == "energy":
            return np.asarray(atoms.get_potential_energies(), dtype=float)
        if color_by == "height":
            if sheet_params(atoms).get("geometry") == "cylinder":
                return np.hypot(atoms.positions[:, 0], atoms.positions[:, 1])
            return atoms.positions[:, 2].copy()
        if color_by == "overlaps":
            from ..contact import overlapping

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


def colors(value_v: np.ndarray, vmin: float | None = None, vmax: float | None = None,
           cmap: str = "viridis") -> np.ndarray:
    """RGBA colours of per-vertex values through a matplotlib colormap.

    Parameters
    ----------
    value_v : array_like
        Values (V,), one per vertex.
    vmin, vmax : float, optional
        The range mapped onto the colormap (values outside are clipped); each
        defaults to the data's finite min or max (:func:`color_range`).
    cmap : str, default "viridis"
        A matplotlib colormap name.

    Returns
    -------
    numpy.ndarray
        uint8 array of shape (V, 4), RGBA in 0..255.

    Raises
    ------
    aseleaf.errors.InputError
        If ``cmap`` is not a matplotlib colormap or the range is not valid.

    Examples
    --------
    >>> colors([0.0, 1.0])
    array([[ 68,   1,  84, 255],
           [253, 231,  37, 255]], dtype=uint8)
    """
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
    """The colour range (vmin, vmax) of a set of values.

    Parameters
    ----------
    value_v : array_like
        Values (V,); non-finite ones are ignored.
    vmin, vmax : float, optional
        Fixed ends; each defaults to the finite data's min or max (0 and 1 when
        no value is finite).

    Returns
    -------
    tuple of float
        (lo, hi). A range of zero width is widened by half its magnitude (at
        least 1e-12) on each side.

    Raises
    ------
    aseleaf.errors.InputError
        If an end is not a finite number or vmax < vmin.

    Examples
    --------
    >>> color_range([1.0, 1.0])
    (0.5, 1.5)
    >>> color_range([0.0, 2.0, float("nan")], vmax=4.0)
    (0.0, 4.0)
    """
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
