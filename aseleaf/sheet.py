"""Sheets as ASE Atoms: :func:`strip`, :func:`cylinder` and :func:`~aseleaf.loading.load`.

A sheet is an :class:`ase.Atoms` with a :class:`~aseleaf.calculator.LeafCalculator`
attached, atoms ordered layer, row, column (:mod:`aseleaf.lattice`), the
material coordinates kept as the per-atom array ``"material"`` and the layer
index as the tags. Like :mod:`ase.build`, the builders return the ideal shape
(no noise) unless asked otherwise; the starting shapes, noisy or not, come
from the registry in :mod:`aseleaf.starts`.
"""

from __future__ import annotations

import math

import numpy as np
from ase import Atoms

from . import starts
from .calculator import LeafCalculator
from .errors import InputError
from .lattice import SheetSpec
from .metric import Metric, from_dict, parse

__all__ = ["strip", "cylinder", "make_sheet"]


def _cell(spec: SheetSpec, X_i3: np.ndarray) -> np.ndarray:
    """The cell: cell[0,0] = λ for an x-periodic strip; y and z lengths only enclose the sheet."""
    span = np.ptp(X_i3, axis=0) + 10 * spec.a
    width = max(span[1], span[2])
    if spec.geometry == "cylinder":
        d = spec.material_length / math.pi + 10 * spec.a
        return np.diag([d, d, span[1]])
    length = spec.period if spec.period is not None else span[0]
    return np.diag([length, width, width])


def make_sheet(spec: SheetSpec, metric: Metric | dict | str, K: float = 1.0,
               start: str = "flat", noise: float = 0.0, seed: int | None = 0,
               contact: bool | dict | None = None, **options) -> Atoms:
    """Atoms for ``spec`` under ``metric``, calculator attached, in the shape of ``start``.

    ``start`` names a shape of :mod:`aseleaf.starts` (``noise``, ``seed`` and
    ``options`` are its options); the default is the ideal flat sheet.
    ``contact`` is the calculator's self-contact option (:mod:`aseleaf.contact`).

    Parameters
    ----------
    spec : aseleaf.lattice.SheetSpec
        The lattice.
    metric : Metric, dict or str
        The imposed metric (a string is √g_xx(x, y)).
    K : float
        The modulus 𝒦 of Eq. `energy2`.
    start, noise, seed, contact, **options
        As for :func:`strip`.

    Returns
    -------
    ase.Atoms
        The sheet with its :class:`~aseleaf.calculator.LeafCalculator`.

    Raises
    ------
    InputError
        For a start that does not apply, or a bad metric or contact option.
    """
    metric = parse(metric) if isinstance(metric, str) else from_dict(metric)
    bad = starts.problems(start, spec, metric, {k: v for k, v in options.items()})
    if bad:
        raise InputError("; ".join(bad))
    calc = LeafCalculator(sheet=spec.todict(), metric=metric.todict(), K=K, contact=contact)
    lat = calc.lattice
    atoms = Atoms(
        symbols=["C"] * len(lat.material_i3),
        positions=lat.material_i3,
        cell=_cell(spec, lat.material_i3),
        pbc=[spec.geometry == "strip" and spec.period is not None, False, False],
        tags=lat.layer_i,
    )
    atoms.set_array("material", lat.material_i3)
    atoms.calc = calc
    atoms.positions = starts.positions(atoms, start, noise=noise, seed=seed, **options)
    return atoms


def strip(nx: int, ny: int, metric: Metric | dict | str, period: float | None = None,
          layers: int = 2, origin: str = "center", a: float = 1.0, K: float = 1.0,
          start: str = "flat", noise: float = 0.0, seed: int | None = 0,
          contact: bool | dict | None = None, **options) -> Atoms:
    """A strip nx atoms long, ny rows wide, ``layers`` layers thick (Sec. III).

    Parameters
    ----------
    nx, ny, layers : int
        Atoms per row (≥ 3), rows (≥ 2) and layers (≥ 2).
    metric : Metric, dict or str
        The imposed metric; a string is √g_xx(x, y) (:func:`aseleaf.metric.parse`).
    period : float, optional
        The x period λ = cell[0, 0]: the material length L = nx·a is held at
        the horizontal distance λ (Eq. `constraint2`). None: free ends.
    origin : {"center", "edge"}
        Where material y = 0 sits: the centre line (Eq. `center`) or the lowest row.
    a, K : float
        Nearest-neighbour distance and the modulus 𝒦 of Eq. `energy2`.
    start : str
        A starting shape of :mod:`aseleaf.starts` that applies to strips (flat,
        analytic, waves, elastica, refine; :func:`aseleaf.starts.applicable`
        says which suit a metric); ``noise`` (units of a), ``seed`` and
        ``options`` are passed to it.
        The default is the ideal flat strip, compressed uniformly into λ.
    contact : None, bool or dict
        Self-contact (:mod:`aseleaf.contact`): True for the defaults (radius a,
        stiffness 1, exclusion 4a), a dict of ``radius``, ``stiffness``,
        ``exclusion``, ``skin``; None (default) for Eq. `energy2` alone.

    Returns
    -------
    ase.Atoms
        The sheet, :class:`~aseleaf.calculator.LeafCalculator` attached, with
        rest lengths² Δ·g·Δ on every nearest-neighbour bond:

        .. math:: E = \\frac{\\mathcal{K}}{2a}\\sum_{\\langle ij\\rangle}
                  \\left[|u_j - u_i|^2 - \\Delta_{ij}\\cdot g\\cdot\\Delta_{ij}\\right]^2

    Raises
    ------
    InputError
        For a bad size, period, origin, metric (not positive definite on the
        sheet), contact option or a start that does not apply.
    """
    spec = SheetSpec(nx=nx, ny=ny, layers=layers, geometry="strip", period=period,
                     origin=origin, a=a)
    return make_sheet(spec, metric, K=K, start=start, noise=noise, seed=seed, contact=contact,
                      **options)


def cylinder(nx: int, ny: int, metric: Metric | dict | str, layers: int = 2,
             origin: str = "edge", a: float = 1.0, K: float = 1.0, start: str = "flat",
             noise: float = 0.0, seed: int | None = 0, contact: bool | dict | None = None,
             **options) -> Atoms:
    """The sheet closed on itself in x: circumference nx·a, radius R∞ = nx·a/2π (Sec. II).

    Parameters
    ----------
    nx, ny, layers, metric, a, K
        As for :func:`strip`; the last column is bonded to the first and no
        periodic cell is used. The axis is z, material y runs along it.
    origin : {"edge", "center"}
        With ``"edge"`` y = 0 is the rim, where Eq. `G-B6`,
        :math:`|R_\\infty\\,\\partial_y\\sqrt{g_{xx}}| \\le 1`, is taken.
    start : {"flat", "taper"}
        ``"flat"``: the cylinder of radius R∞. ``"taper"``: the surface of
        revolution of radius ≈ R∞√g_xx(y) (:func:`aseleaf.starts.taper`),
        which long sheets need: on the cylinder their narrow end starts
        stretched many times its rest length. ``noise`` (radial, units of a)
        and ``seed`` go to the start.
    contact : None, bool or dict
        Self-contact, as for :func:`strip`.

    Returns
    -------
    ase.Atoms
        The cylinder with its :class:`~aseleaf.calculator.LeafCalculator`.
    """
    if start == "cylinder":
        raise InputError("start='cylinder' is called 'flat' (the sheet rolled onto the "
                         "cylinder of radius R∞); valid starts for a cylinder are 'flat' and "
                         "'taper'")
    spec = SheetSpec(nx=nx, ny=ny, layers=layers, geometry="cylinder", origin=origin, a=a)
    return make_sheet(spec, metric, K=K, start=start, noise=noise, seed=seed, contact=contact,
                      **options)
