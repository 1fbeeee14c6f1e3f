"""The waves of an x-periodic strip, row by row: wave number against y, and its generations.

Each mid-surface row j (material y_j) of a strip is a closed curve over one
period. Its displacement from its mean line, d_ji = (y_ji − ȳ_j, z_ji − z̄_j),
is Fourier-analysed along the row's nx columns (:func:`row_spectrum`):
|d̂_jm| is the amplitude of m waves per period λ, and it does not change when
the strip turns about x, the one rotation its period leaves free. A row's
dominant mode is the m ≥ 1 of the largest slope amplitude m·|d̂_jm| (the
spectrum of ∂d/∂x), so that one slow undulation of the whole row, which
can be the largest |d̂| when the edge is strongly stretched (s = 3: |d̂_1| =
10.6 a beside |d̂_5| = 6.4 a on a sheet with five folds a period), does not
hide its waves; a row whose dominant amplitude |d̂_m| is below ``floor`` is
flat (m = 0). A generation is a run of rows,
from the edge inwards, with one dominant mode (Fig. `Membrane_setup` has two:
6 waves a period at the edge, 2 further in). Runs shorter than ``min_rows``
are noise at a change of mode and join the run before them.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .errors import InputError

__all__ = ["Generation", "row_spectrum", "dominant_modes", "generations", "edge_waves"]

#: amplitude (units of a) below which a row counts as flat
FLOOR = 0.1
#: the fewest rows a generation spans; shorter runs join the one before them
MIN_ROWS = 3


@dataclass(frozen=True)
class Generation:
    """Rows ``first``..``last`` (material y from ``y0`` to ``y1``) with ``m`` waves a period;
    ``amplitude`` the largest |d̂_m| among them (units of a).

    Parameters
    ----------
    m : int
        The dominant mode of the rows: waves a period (0: flat).
    first, last : int
        The first and last mid-surface row of the generation (row 0 the edge), inclusive.
    y0, y1 : float
        The material y of rows ``first`` and ``last``, in a.
    amplitude : float
        The largest dominant amplitude |d̂_m| among the rows, in a.
    """

    m: int
    first: int
    last: int
    y0: float
    y1: float
    amplitude: float


def _rows(atoms) -> tuple[np.ndarray, np.ndarray]:
    """(y_j, pos_ji3): material y and mid-surface positions of each row, nx columns."""
    from . import mesh

    nx, ny, _, unrolled, _ = mesh.grid_shape(atoms)
    if not unrolled:
        raise InputError("wave numbers need an x-periodic strip (aseleaf.strip with a "
                         "period); this sheet is a cylinder or has free ends")
    y_j = mesh.vertices(atoms, material=True)[:, 1].reshape(ny, nx + 1)[:, 0]
    return y_j, mesh.vertices(atoms).reshape(ny, nx + 1, 3)[:, :nx]


def row_spectrum(atoms) -> tuple[np.ndarray, np.ndarray]:
    """(y_j, amplitude_jm): |d̂_jm| of each mid-surface row, m = 0 .. nx/2 (module docstring).

    A row laid on y = A cos(2πm x/λ), z = 0 or on z = A cos(2πm x/λ) gives A at m.

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic strip (:func:`aseleaf.strip` with a period) with a
        :class:`~aseleaf.calculator.LeafCalculator` attached.

    Returns
    -------
    y_j : numpy.ndarray
        Shape (ny,): material y of each mid-surface row, in a (row 0 the edge).
    amplitude_jm : numpy.ndarray
        Shape (ny, nx//2 + 1): |d̂_jm| of row j at m waves a period, in a.

    Raises
    ------
    InputError
        If the sheet is not an x-periodic strip.
    """
    y_j, pos_ji3 = _rows(atoms)
    d_ji2 = pos_ji3[:, :, 1:] - pos_ji3[:, :, 1:].mean(axis=1, keepdims=True)
    nx = pos_ji3.shape[1]
    spec_jm2 = np.abs(np.fft.rfft(d_ji2, axis=1)) * 2 / nx
    return y_j, np.sqrt((spec_jm2**2).sum(axis=2))


def dominant_modes(atoms, floor: float = FLOOR) -> dict[str, np.ndarray]:
    """Per row: ``y`` (material), ``m`` (dominant mode of the slope, 0 if flat),
    ``amplitude`` (its |d̂|).

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic strip (:func:`aseleaf.strip` with a period) with a
        :class:`~aseleaf.calculator.LeafCalculator` attached.
    floor : float, optional
        Amplitude, in units of a, below which a row counts as flat (default ``FLOOR``).

    Returns
    -------
    dict of str to numpy.ndarray
        ``y`` (shape (ny,), material y in a), ``m`` (shape (ny,), int: the m ≥ 1 of the
        largest m·|d̂_jm|, or 0 where its |d̂_jm| < ``floor``·a) and ``amplitude``
        (shape (ny,), that mode's |d̂_jm| in a).

    Raises
    ------
    InputError
        If the sheet is not an x-periodic strip.
    """
    y_j, amp_jm = row_spectrum(atoms)
    a = float(atoms.calc.parameters["sheet"].get("a", 1.0))
    m_m = np.arange(amp_jm.shape[1])
    m_j = (m_m[None, 1:] * amp_jm[:, 1:]).argmax(axis=1) + 1  # the slope's strongest mode
    peak_j = amp_jm[np.arange(len(y_j)), m_j]
    return {"y": y_j, "m": np.where(peak_j >= floor * a, m_j, 0), "amplitude": peak_j}


def generations(atoms, floor: float = FLOOR, min_rows: int = MIN_ROWS) -> list[Generation]:
    """The generations from the edge (row 0) inwards, flat runs (m = 0) included.

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic strip (:func:`aseleaf.strip` with a period) with a
        :class:`~aseleaf.calculator.LeafCalculator` attached.
    floor : float, optional
        Amplitude, in units of a, below which a row counts as flat (default ``FLOOR``).
    min_rows : int, optional
        The fewest rows a generation spans; shorter runs join the one before them
        (default ``MIN_ROWS``).

    Returns
    -------
    list of Generation
        The runs of rows with one dominant mode, from the edge inwards; together they
        cover every row.

    Raises
    ------
    InputError
        If the sheet is not an x-periodic strip, or ``min_rows`` is not a whole number ≥ 1.
    """
    return _runs(dominant_modes(atoms, floor), min_rows)


def _runs(rows: dict[str, np.ndarray], min_rows: int) -> list[Generation]:
    """The generations of :func:`dominant_modes`'s ``rows``."""
    if not (isinstance(min_rows, int) and min_rows >= 1):
        raise InputError(f"min_rows must be a whole number ≥ 1, got {min_rows!r}")
    m_j, y_j, amp_j = rows["m"], rows["y"], rows["amplitude"]
    runs: list[list[int]] = []  # [m, first, last]
    for j, m in enumerate(m_j):
        if runs and runs[-1][0] == m:
            runs[-1][2] = j
        else:
            runs.append([int(m), j, j])
    merged: list[list[int]] = []
    for run in runs:
        if merged and (run[2] - run[1] + 1 < min_rows or merged[-1][0] == run[0]):
            merged[-1][2] = run[2]  # too short to be a generation: part of the one before
        else:
            merged.append(run)
    return [Generation(m=m, first=i, last=k, y0=float(y_j[i]), y1=float(y_j[k]),
                       amplitude=float(amp_j[i:k + 1].max())) for m, i, k in merged]


def edge_waves(atoms, floor: float = FLOOR, min_rows: int = MIN_ROWS) -> dict[str, Any]:
    """The waves at the edge (row 0) and their generations, as flat values for ase.db.

    ``edge_mode`` (m at row 0), ``edge_wavelength`` (the period over m, in the
    lab's x; None if the edge is flat), ``edge_amplitude`` (the largest distance
    of an edge atom from the edge row's mean line, units of a), ``generations``
    (the m of each generation from the edge), ``n_generations`` (those with
    m > 0), ``transitions`` (the material y at which each generation after the
    first begins) and ``generation_table`` (:class:`Generation` fields).

    Parameters
    ----------
    atoms : ase.Atoms
        An x-periodic strip (:func:`aseleaf.strip` with a period) with a
        :class:`~aseleaf.calculator.LeafCalculator` attached.
    floor : float, optional
        Amplitude, in units of a, below which a row counts as flat (default ``FLOOR``).
    min_rows : int, optional
        The fewest rows a generation spans; shorter runs join the one before them
        (default ``MIN_ROWS``).

    Returns
    -------
    dict of str to Any
        The keys above: ``edge_mode`` (int), ``edge_wavelength`` (float or None),
        ``edge_amplitude`` (float), ``generations`` (list of int), ``n_generations``
        (int), ``transitions`` (list of float) and ``generation_table`` (list of dict).

    Raises
    ------
    InputError
        If the sheet is not an x-periodic strip, or ``min_rows`` is not a whole number ≥ 1.
    """
    rows = dominant_modes(atoms, floor)  # the spectrum once, for the edge and the runs
    gens = _runs(rows, min_rows)
    _, pos_ji3 = _rows(atoms)
    d_i2 = pos_ji3[0, :, 1:] - pos_ji3[0, :, 1:].mean(axis=0)
    m0 = int(rows["m"][0])
    period = float(atoms.cell[0, 0])
    return {"edge_mode": m0, "edge_wavelength": period / m0 if m0 else None,
            "edge_amplitude": float(np.sqrt((d_i2**2).sum(axis=1)).max()),
            "generations": [g.m for g in gens],
            "n_generations": sum(1 for g in gens if g.m > 0),
            "transitions": [g.y0 for g in gens[1:]],
            "generation_table": [asdict(g) for g in gens]}
