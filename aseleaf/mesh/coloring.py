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
    """Per-atom scalars (N,): ``"energy"`` (atoms.get_potential_energies(), 𝒦a³ per atom),
    ``"height"`` (z, or the radius for a cylinder), ``"overlaps"`` (1 for the atoms
    :func:`aseleaf.contact.overlaps` counts, else 0), the name of a per-atom array of
    ``atoms``, or an array of length N."""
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
