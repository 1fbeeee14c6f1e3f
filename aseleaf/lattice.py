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

from . import kernels as _kernels
from .errors import InputError
from .metric import Metric, from_dict

__all__ = ["SheetSpec", "Lattice", "build_lattice", "material_positions", "material_bonds",
           "row_rest_lengths", "depends_on_x", "ROW", "LAYER_SHIFT", "LAYER_GAP"]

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
    """Material positions and rest lengths of a sheet; bonds by index arithmetic.

    Atoms are ordered layer, row, column, so the bonds are fixed offsets in
    that grid (:mod:`aseleaf._kernels`) and are not stored. ``rest`` holds the
    rest lengths² flat: per (layer, row, bond direction) when the metric
    depends on y alone (``width`` 1), per bond otherwise (``width`` nx + 2: the
    bond from column c at c + 1, ghost columns for the wrapped neighbours);
    the in-layer directions first (:attr:`rest_in`), then those to the layer
    above (:attr:`rest_up`), then ``width`` zeros.

    ``material_i3``, ``layer_i`` and the per-bond arrays ``i_b``, ``j_b``,
    ``shift_b``, ``rest2_b`` (bonds row by row, direction by direction,
    i_b < j_b) are computed on each access in O(N) and not kept: the
    calculator needs none of them.
    """

    spec: SheetSpec
    rest: np.ndarray = field(repr=False)
    width: int = 1

    @property
    def by_row(self) -> bool:
        """Whether the rest lengths are per (layer, row, direction): a metric of y alone."""
        return self.width == 1

    @property
    def rest_in(self) -> np.ndarray:
        """In-layer rest lengths² (layers, ny, 3[, nx + 2]), a view of ``rest``."""
        s = self.spec
        n = s.layers * s.ny * 3 * self.width
        return self.rest[:n].reshape((s.layers, s.ny, 3) + self._tail)

    @property
    def rest_up(self) -> np.ndarray:
        """Rest lengths² to the layer above (layers − 1, ny, 3[, nx + 2]), a view of ``rest``."""
        s = self.spec
        n0 = s.layers * s.ny * 3 * self.width
        n1 = n0 + (s.layers - 1) * s.ny * 3 * self.width
        return self.rest[n0:n1].reshape((s.layers - 1, s.ny, 3) + self._tail)

    @property
    def _tail(self) -> tuple[int, ...]:
        return () if self.width == 1 else (self.width,)

    @property
    def material_i3(self) -> np.ndarray:
        """Flat unstretched positions X_i (N, 3)."""
        return material_positions(self.spec)[0]

    @property
    def layer_i(self) -> np.ndarray:
        """Layer index of each atom (int16)."""
        s = self.spec
        return np.repeat(np.arange(s.layers, dtype=np.int16), s.ny * s.nx)

    @property
    def n_bonds(self) -> int:
        s = self.spec
        return int(_kernels.bond_count(s.nx, s.ny, s.layers, s.periodic))

    @property
    def i_b(self) -> np.ndarray:
        """int32 first atom of each bond."""
        return _bond_indices(self.spec, "i")[0]

    @property
    def j_b(self) -> np.ndarray:
        """int32 second atom of each bond."""
        return _bond_indices(self.spec, "j")[1]

    @property
    def shift_b(self) -> np.ndarray:
        """int8 number of material lengths the bond wraps in x."""
        return _bond_indices(self.spec, "s")[2]

    @property
    def rest2_b(self) -> np.ndarray:
        """Δ_b·g·Δ_b of each bond, in the order of ``i_b``."""
        s, no = self.spec, np.empty(0, dtype=np.int32)
        out = np.empty(self.n_bonds)
        _kernels.fill_bonds(s.nx, s.ny, s.layers, s.periodic, self.rest, self.width, no, no,
                            np.empty(0, dtype=np.int8), out)
        return out


def material_positions(spec: SheetSpec) -> tuple[np.ndarray, np.ndarray]:
    """Flat material positions X_i (N, 3) and layer indices, ordered layer, row, column.

    In O(N), one pass (:func:`aseleaf._kernels.fill_positions`); the centre line
    (``origin="center"``) is the mean y of the rows, each of nx atoms.
    """
    k, j = np.arange(spec.layers), np.arange(spec.ny)
    y_kr = (j * ROW)[None, :] + ((k % 2) * LAYER_SHIFT)[:, None]
    if spec.origin == "center":
        y_kr = y_kr - y_kr.mean()
    z_k = (k - 0.5 * (spec.layers - 1)) * LAYER_GAP
    X = np.empty((spec.layers * spec.ny * spec.nx, 3))
    _kernels.fill_positions(spec.nx, spec.ny, spec.layers, y_kr, z_k, float(spec.a), X)
    return X, np.repeat(k.astype(np.int16), spec.ny * spec.nx)


def _bond_indices(spec: SheetSpec, which: str = "ijs") -> tuple[np.ndarray, ...]:
    """(i_b, j_b, shift_b) by index arithmetic, i_b < j_b; only those named in ``which``."""
    n = int(_kernels.bond_count(spec.nx, spec.ny, spec.layers, spec.periodic))
    i_b = np.empty(n if "i" in which else 0, dtype=np.int32)
    j_b = np.empty(n if "j" in which else 0, dtype=np.int32)
    shift_b = np.empty(n if "s" in which else 0, dtype=np.int8)
    _kernels.fill_bonds(spec.nx, spec.ny, spec.layers, spec.periodic, np.empty(1), 1, i_b, j_b,
                        shift_b, np.empty(0))
    return i_b, j_b, shift_b


def material_bonds(spec: SheetSpec, X_i3: np.ndarray) -> tuple[np.ndarray, ...]:
    """Nearest-neighbour pairs (i_b, j_b, shift_b, Δ_b) of the flat material lattice.

    Found by index arithmetic on the (layer, row, column) grid in O(N), not by
    a neighbour search; ``tests/test_bonds.py`` checks them against one.
    """
    i_b, j_b, shift_b = _bond_indices(spec)
    delta_b3 = X_i3[j_b] - X_i3[i_b]
    delta_b3[:, 0] += shift_b * spec.material_length
    return i_b, j_b, shift_b, delta_b3


def _forward_grid(spec: SheetSpec) -> np.ndarray:
    """(k2, r2, o) of forward bond d from each row: int array (layers, ny, 6, 3), k2 = −1: none."""
    out = np.empty((spec.layers, spec.ny, 6, 3), dtype=np.int64)
    _kernels.forward_grid(spec.ny, spec.layers, out)
    return out


def depends_on_x(metric: Metric) -> bool:
    """Whether g may vary with x (False only when that is certain): the variables an
    expression uses come from its parse in :mod:`aseleaf.metric`."""
    from .metric import DiagonalMetric, Expression, Tensor

    if isinstance(metric, DiagonalMetric):
        return False
    if isinstance(metric, Expression | Tensor):
        return "x" in metric.variables
    return True


def _bond_geometry(spec: SheetSpec, X_i3: np.ndarray, grid: np.ndarray, k, r, d, cols):
    """Midpoint x, y, Δ and validity of forward bonds d of rows (k, r) from columns ``cols``.

    k, r, d and cols broadcast together; a column whose partner falls off a
    free end is marked invalid (and measured to a clamped partner).
    """
    nx, ny = spec.nx, spec.ny
    k2, r2, o = grid[k, r, d, 0], grid[k, r, d, 1], grid[k, r, d, 2]
    c2 = cols + o
    if spec.periodic:
        valid = np.ones(c2.shape, dtype=bool)
        shift = (c2 >= nx).astype(np.int64) - (c2 < 0)
    else:
        valid = (c2 >= 0) & (c2 < nx)
        shift = np.zeros(c2.shape, dtype=np.int64)
        c2 = np.clip(c2, 0, nx - 1)
    i = (k * ny + r) * nx + cols
    j = (k2 * ny + r2) * nx + c2 - shift * nx
    delta = X_i3[j] - X_i3[i]
    delta[..., 0] += shift * spec.material_length
    mid_x = X_i3[i, 0] + 0.5 * delta[..., 0]
    if spec.periodic:
        mid_x %= spec.material_length
    return mid_x, X_i3[i, 1] + 0.5 * delta[..., 1], delta, valid


def _rest_tables(spec: SheetSpec, metric: Metric, X_i3: np.ndarray):
    """(rest, width) of :class:`Lattice`, the metric checked at atoms and bond midpoints."""
    L, ny, nx = spec.layers, spec.ny, spec.nx
    grid = _forward_grid(spec)
    k, r, d = (a[:, None] for a in np.nonzero(grid[..., 0] >= 0))
    if not depends_on_x(metric):  # one rest length per (layer, row, direction)
        starts = np.arange(L * ny) * nx  # column 0 of each row: the first atom of its y
        metric.check(X_i3[starts, 0], X_i3[starts, 1])
        mx, my, delta, _ = _bond_geometry(spec, X_i3, grid, k, r, d, np.ones(1, dtype=np.int64))
        metric.check(mx, my)
        rest = np.zeros((L, ny, 6))
        rest[k[:, 0], r[:, 0], d[:, 0]] = metric.rest_length2(mx[:, 0], my[:, 0], delta[:, 0])
    else:
        metric.check(X_i3[:, 0], X_i3[:, 1])
        rest = np.zeros((L, ny, 6, nx + 2))
        cols, step = np.arange(nx), max(1, 2**20 // nx)
        for s in range(0, len(k), step):  # blocks of rows: O(2^20) temporaries
            kk, rr, dd = k[s:s + step], r[s:s + step], d[s:s + step]
            mx, my, delta, ok = _bond_geometry(spec, X_i3, grid, kk, rr, dd, cols)
            metric.check(mx[ok], my[ok])
            r2 = metric.rest_length2(mx.ravel(), my.ravel(), delta.reshape(-1, 3))
            rest[kk[:, 0], rr[:, 0], dd[:, 0], 1:nx + 1] = np.where(ok, r2.reshape(mx.shape), 0.0)
        if spec.periodic:
            rest[..., 0], rest[..., nx + 1] = rest[..., nx], rest[..., 1]
    width = 1 if rest.ndim == 3 else nx + 2
    return np.concatenate([rest[:, :, :3].ravel(), rest[:L - 1, :, 3:].ravel(),
                           np.zeros(width)]), width


def build_lattice(spec: SheetSpec, metric: Metric | dict) -> Lattice:
    """Rest lengths Δ·g·Δ of the bonds of ``spec`` under ``metric`` (Eq. `energy2`).

    The metric is checked finite and positive definite at every atom and every
    bond midpoint (once per row for a metric of y alone); a failure names the
    material row y where it fails.
    """
    metric = from_dict(metric)
    X_i3, _ = material_positions(spec)
    rest, width = _rest_tables(spec, metric, X_i3)
    return Lattice(spec, rest, width)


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
