"""The sheet: stacked triangular layers with an imposed metric (Sec. III).

``layers`` triangular layers of nearest-neighbour distance a, stacked as in
hcp (ABAB: layer k is shifted by (k mod 2)·a/√3 along y and sits k·a√(2/3)
above layer 0), a bond of every layer along x. Material coordinates X_i are
the flat, unstretched positions; every nearest-neighbour pair is a bond b
with material vector Δ_b = X_j + n_b L x̂ − X_i (n_b = the number of times it
wraps the material length L = nx·a) and rest length² Δ_b·g·Δ_b, the metric
taken at the bond midpoint (x, y) in material coordinates.

This module is the pure lattice: indices, bonds and rest lengths, no Atoms
and no calculator (the Atoms are made by :mod:`aseleaf.sheet`). Two
geometries share it:

* a **strip** (:func:`aseleaf.strip`), x-periodic with period λ = cell[0,0] when
  ``period`` is given (bonds across the boundary carry their shift n_b, so
  u_ij = u_j + n_b·cell[0] − u_i), free ends otherwise;
* a **cylinder** (:func:`aseleaf.cylinder`), closed on itself in x: the last column
  is bonded to the first and no periodic cell is used.

Material y: with ``origin="center"`` y = 0 is the strip's centre line (the
mean y of all atoms); with ``origin="edge"`` y = 0 is the lowest row of
layer 0 and y grows across the sheet. Material z = 0 is the mid-plane
between the layers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .errors import InputError
from .metric import Metric, from_dict

__all__ = ["SheetSpec", "Lattice", "build_lattice", "material_positions", "material_bonds",
           "row_rest_lengths", "ROW", "LAYER_SHIFT", "LAYER_GAP"]

ROW = math.sqrt(3.0) / 2.0        # row spacing / a
LAYER_SHIFT = 1.0 / math.sqrt(3.0)  # y shift of the B layer / a
LAYER_GAP = math.sqrt(2.0 / 3.0)    # layer spacing / a (t of the paper for two layers)
GEOMETRIES = ("strip", "cylinder")
ORIGINS = ("center", "edge")


@dataclass(frozen=True)
class SheetSpec:
    """Everything that fixes the lattice and its bonds (the metric aside)."""

    nx: int
    ny: int
    layers: int = 2
    geometry: str = "strip"
    period: float | None = None   # strips: λ of the x-periodic cell; None = free ends
    origin: str = "center"
    a: float = 1.0

    def __post_init__(self):
        errors = self.problems()
        if errors:
            raise InputError("; ".join(errors))

    def problems(self) -> list[str]:
        """Every problem with these values (empty when valid)."""
        out = []
        for name, low in (("nx", 3), ("ny", 2), ("layers", 2)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < low:
                out.append(f"{name} must be an integer ≥ {low}, got {v!r}")
        if self.geometry not in GEOMETRIES:
            out.append(f"geometry must be one of {', '.join(GEOMETRIES)}, got {self.geometry!r}")
        if self.origin not in ORIGINS:
            out.append(f"origin must be one of {', '.join(ORIGINS)}, got {self.origin!r}")
        if not _positive_finite(self.a):
            out.append(f"a must be a positive number, got {self.a!r}")
        if self.period is not None:
            if self.geometry == "cylinder":
                out.append("a cylinder closes on itself; it takes no period")
            elif not _positive_finite(self.period):
                out.append(f"period must be a positive number (the x period λ), got "
                           f"{self.period!r}")
        return out

    @property
    def periodic(self) -> bool:
        """Whether material x wraps (x-periodic strip or closed cylinder)."""
        return self.geometry == "cylinder" or self.period is not None

    @property
    def material_length(self) -> float:
        """L = nx·a, the material length along x."""
        return self.nx * self.a

    def todict(self) -> dict[str, Any]:
        return asdict(self)


def _positive_finite(v: Any) -> bool:
    return (not isinstance(v, bool) and isinstance(v, int | float | np.floating | np.integer)
            and math.isfinite(v) and v > 0)


@dataclass
class Lattice:
    """Material positions and bonds of a sheet (arrays: ``_i`` per atom, ``_b`` per bond)."""

    spec: SheetSpec
    material_i3: np.ndarray   # flat unstretched positions X_i
    layer_i: np.ndarray       # layer index of each atom
    i_b: np.ndarray           # int32 first atom
    j_b: np.ndarray           # int32 second atom
    shift_b: np.ndarray       # int8 number of material lengths the bond wraps in x
    rest2_b: np.ndarray = field(repr=False)  # Δ_b·g·Δ_b

    @property
    def n_bonds(self) -> int:
        return len(self.i_b)


def material_positions(spec: SheetSpec) -> tuple[np.ndarray, np.ndarray]:
    """Flat material positions X_i (N, 3) and layer indices, ordered layer, row, column."""
    k, j, i = np.meshgrid(np.arange(spec.layers), np.arange(spec.ny), np.arange(spec.nx),
                          indexing="ij")
    k, j, i = k.ravel(), j.ravel(), i.ravel()
    X = np.empty((len(i), 3))
    X[:, 0] = i + 0.5 * (j % 2)
    X[:, 1] = j * ROW + (k % 2) * LAYER_SHIFT
    X[:, 2] = (k - 0.5 * (spec.layers - 1)) * LAYER_GAP
    if spec.origin == "center":
        X[:, 1] -= X[:, 1].mean()
    return X * spec.a, k.astype(np.int16)


def material_bonds(spec: SheetSpec, X_i3: np.ndarray) -> tuple[np.ndarray, ...]:
    """Nearest-neighbour pairs (i_b, j_b, shift_b, Δ_b) of the flat material lattice."""
    from ase.neighborlist import primitive_neighbor_list

    L = spec.material_length
    lo = X_i3.min(axis=0) - spec.a
    span = np.ptp(X_i3, axis=0) + 2 * spec.a
    cell = np.diag([L if spec.periodic else span[0], span[1], span[2]])
    pos = X_i3 - np.where(spec.periodic, [0.0, lo[1], lo[2]], lo)
    i_b, j_b, S_b3 = primitive_neighbor_list(
        "ijS", [spec.periodic, False, False], cell, pos, 1.2 * spec.a, self_interaction=False)
    keep = (i_b < j_b) | ((i_b == j_b) & (S_b3[:, 0] > 0))
    i_b, j_b, shift_b = i_b[keep], j_b[keep], S_b3[keep, 0]
    delta_b3 = X_i3[j_b] - X_i3[i_b]
    delta_b3[:, 0] += shift_b * L
    order = np.lexsort((j_b, i_b))
    return (i_b[order].astype(np.int32), j_b[order].astype(np.int32),
            shift_b[order].astype(np.int8), delta_b3[order])


def build_lattice(spec: SheetSpec, metric: Metric | dict) -> Lattice:
    """Bonds and rest lengths Δ·g·Δ of ``spec`` under ``metric`` (Eq. `energy2`).

    The metric is checked finite and positive definite at every atom and every
    bond midpoint; a failure names the material row y where it fails.
    """
    metric = from_dict(metric)
    X_i3, layer_i = material_positions(spec)
    i_b, j_b, shift_b, delta_b3 = material_bonds(spec, X_i3)
    mid_b3 = X_i3[i_b] + 0.5 * delta_b3
    if spec.periodic:
        mid_b3[:, 0] %= spec.material_length
    metric.check(X_i3[:, 0], X_i3[:, 1])
    metric.check(mid_b3[:, 0], mid_b3[:, 1])
    rest2_b = metric.rest_length2(mid_b3[:, 0], mid_b3[:, 1], delta_b3)
    return Lattice(spec, X_i3, layer_i, i_b, j_b, shift_b, np.ascontiguousarray(rest2_b))


def row_rest_lengths(lat: Lattice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y_k, length_k, row_i): each material row's y, its rest length along x, and each atom's row.

    A row is a line of atoms of one material y (rows of different layers at
    the same y share one entry); its rest length is the sum of the rest
    lengths of its x-bonds, nx·a·√g_xx(y) for a metric of y alone, averaged
    over the layers that share it. Free-ended strips have nx − 1 x-bonds a row.
    """
    spec, X = lat.spec, lat.material_i3
    y_k, row_i = np.unique(np.round(X[:, 1] / spec.a, 9), return_inverse=True)
    delta_b3 = X[lat.j_b] - X[lat.i_b]
    along_x_b = (np.abs(delta_b3[:, 1]) < 1e-9 * spec.a) & (np.abs(delta_b3[:, 2]) < 1e-9 * spec.a)
    length_k = np.zeros(len(y_k))
    np.add.at(length_k, row_i[lat.i_b[along_x_b]], np.sqrt(lat.rest2_b[along_x_b]))
    rows_k = np.bincount(row_i, minlength=len(y_k)) / spec.nx  # layers sharing that y
    return y_k * spec.a, length_k / rows_k, row_i
