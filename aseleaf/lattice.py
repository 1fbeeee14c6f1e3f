"""The sheet: stacked triangular layers with an imposed metric (Sec. III).

``layers`` triangular layers of nearest-neighbour distance a, stacked as in
hcp (ABAB: layer k is shifted by (k mod 2)·a/√3 along y and sits k·a√(2/3)
above layer 0), a bond of every layer along x. Material coordinates X_i are
the flat, unstretched positions; every nearest-neighbour pair is a bond b
with material vector Δ_b = X_j + n_b L x̂ − X_i (n_b = the number of times it
wraps the material length L = nx·a) and rest length² Δ_b·g·Δ_b, the metric
taken at the bond midpoint (x, y) in material coordinates.

Two geometries share this lattice:

* a **strip** (:func:`strip`), x-periodic with period λ = cell[0,0] when
  ``period`` is given (bonds across the boundary carry their shift n_b, so
  u_ij = u_j + n_b·cell[0] − u_i), free ends otherwise;
* a **cylinder** (:func:`cylinder`), closed on itself in x: the last column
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
from ase import Atoms

from . import _kernels
from .errors import InputError
from .metric import Metric, from_dict

__all__ = ["SheetSpec", "Lattice", "build_lattice", "strip", "cylinder", "flat_positions",
           "taper_profile", "taper_positions",
           "row_rest_lengths", "wave_positions"]

ROW = math.sqrt(3.0) / 2.0        # row spacing / a
LAYER_SHIFT = 1.0 / math.sqrt(3.0)  # y shift of the B layer / a
LAYER_GAP = math.sqrt(2.0 / 3.0)    # layer spacing / a (t of the paper for two layers)
GEOMETRIES = ("strip", "cylinder")
ORIGINS = ("center", "edge")
STARTS = ("flat", "taper")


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


def _depends_on_x(metric: Metric) -> bool:
    """Whether g may vary with x (False only when that is certain)."""
    import ast

    from .metric import DiagonalMetric, Expression, Tensor

    def uses_x(text: str) -> bool:
        return any(isinstance(n, ast.Name) and n.id == "x"
                   for n in ast.walk(ast.parse(text.strip(), mode="eval")))

    if isinstance(metric, DiagonalMetric):
        return False
    if isinstance(metric, Expression):
        return uses_x(metric.text)
    if isinstance(metric, Tensor):
        return any(uses_x(t) for t in metric.texts.values())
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
    if not _depends_on_x(metric):  # one rest length per (layer, row, direction)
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


def flat_positions(spec: SheetSpec, material_i3: np.ndarray, noise: float = 1e-3,
                   seed: int | None = 0) -> np.ndarray:
    """The flat starting shape, with seeded z-noise of amplitude ``noise``·a.

    A periodic strip is compressed uniformly in x into its period λ; a
    cylinder is rolled onto a circle of circumference nx·a (radius
    R∞ = nx·a/2π) about the z axis, material y along the axis (z).
    """
    X = np.asarray(material_i3, dtype=float)
    rng = np.random.default_rng(seed)
    kick_i = noise * spec.a * rng.standard_normal(len(X))
    if spec.geometry == "cylinder":
        R_inf = spec.material_length / (2 * math.pi)
        phi = X[:, 0] / R_inf
        r = R_inf + X[:, 2] + kick_i
        return np.column_stack([r * np.cos(phi), r * np.sin(phi), X[:, 1]])
    pos = X.copy()
    if spec.period is not None:
        pos[:, 0] *= spec.period / spec.material_length
    pos[:, 2] += kick_i
    return pos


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


def taper_profile(lat: Lattice) -> dict[str, np.ndarray]:
    """The meridian of a cylinder's tapered start: per material row y_k (all layers).

    Each row wants the radius r0(y) = C(y)/2π, C(y) the sum of the rest lengths
    of its x-bonds (R∞√g_xx(y) for a metric of y alone). A surface of
    revolution with g_yy = 1 has a unit-speed meridian, |dr/dy| ≤ 1, so the
    start takes the largest such r(y) ≤ r0(y),

        r(y) = min over rows y' of r0(y') + |y − y'|,

    and z(y) = ∫ √(1 − r'²) dy. Where r0 is no steeper than that (bound ≤ 1,
    Eq. `G-B6`) r = r0: the axisymmetric embedding of the metric. Where it is
    steeper (the rim above the bound) the rows start shorter than their rest
    length: compressed, never stretched. Returns y, r0, r, z and the unit
    tangent (dr, dz)/dy of the meridian at each row.
    """
    spec = lat.spec
    if spec.geometry != "cylinder":
        raise InputError(f"a tapered start is for cylinders, not a {spec.geometry!r}")
    y_k, length_k, row_i = row_rest_lengths(lat)
    r0_k = length_k / (2 * math.pi)
    r_k = (r0_k[None, :] + np.abs(y_k[:, None] - y_k[None, :])).min(axis=1)
    slope_k = np.clip(np.diff(r_k) / np.diff(y_k), -1.0, 1.0)
    dzdy_k = np.sqrt(1.0 - slope_k**2)
    z_k = np.concatenate([[0.0], np.cumsum(dzdy_k * np.diff(y_k))])
    t_k = np.column_stack([slope_k, dzdy_k])
    t_k = np.vstack([t_k[:1], 0.5 * (t_k[1:] + t_k[:-1]), t_k[-1:]])
    t_k /= np.linalg.norm(t_k, axis=1, keepdims=True)
    return {"y": y_k, "r0": r0_k, "r": r_k, "z": z_k, "tangent": t_k, "row_i": row_i}


def taper_positions(lat: Lattice, noise: float = 1e-3, seed: int | None = 0) -> np.ndarray:
    """A cylinder started on the surface of revolution of :func:`taper_profile` (Sec. II).

    An atom at material (x, y, Z) sits at angle 2πx/(nx·a) on the meridian
    point of its row, moved by Z along the meridian's normal, with seeded
    radial noise of amplitude ``noise``·a to let it buckle.
    """
    p = taper_profile(lat)
    X, k = lat.material_i3, p["row_i"]
    t_i2 = p["tangent"][k]
    kick_i = noise * lat.spec.a * np.random.default_rng(seed).standard_normal(len(X))
    r_i = p["r"][k] + X[:, 2] * t_i2[:, 1] + kick_i   # normal (n_r, n_z) = (dz, −dr)/dy
    z_i = p["z"][k] - X[:, 2] * t_i2[:, 0]
    phi_i = X[:, 0] * (2 * math.pi / lat.spec.material_length)
    return np.column_stack([r_i * np.cos(phi_i), r_i * np.sin(phi_i), z_i])


def wave_positions(lat: Lattice, modes, seed: int | None = 0, samples: int = 4096) -> np.ndarray:
    """An x-periodic strip started with every row as long as its rest length, in waves.

    ``modes`` is a sequence of (m, A, ℓ): m waves per period with weight
    A·e^(−y/ℓ) at material y (ℓ = inf: the same weight across the sheet).
    Row y, of rest length S(y) > λ (:func:`row_rest_lengths`), is laid on the
    curve of arclength s ∈ [0, S] whose tangent angle is

        θ(s) = c_y Σ A e^(−y/ℓ) sin(2πms/S + φ_m),

    c_y > 0 chosen so that the curve advances by exactly λ over its length
    (∫cos θ ds = λ), any drift in z over the period taken out linearly; its
    atoms are spaced evenly in s and the layers sit along the normal. The
    curvature θ′ is smooth and bounded (c_y·Σ 2πmA/S), so even a row many times
    longer than λ folds into round waves, not cusps. Rows no longer than λ lie
    flat. The phases φ_m are drawn from ``seed``. This lets a sheet whose edge
    is far longer than its period (Fig. `Membrane_setup`) start with its rows
    at rest instead of crushed.
    """
    from scipy.optimize import brentq

    spec, X = lat.spec, lat.material_i3
    if spec.geometry != "strip" or spec.period is None:
        raise InputError("a wave start is for x-periodic strips (give a period)")
    modes = [(int(m), float(A), float(ell)) for m, A, ell in modes]
    if not modes or any(m < 1 or not (A > 0 and ell > 0) for m, A, ell in modes):
        raise InputError(f"modes must be (m ≥ 1, A > 0, ℓ > 0) triples, got {modes!r}")
    lam, L = spec.period, spec.material_length
    phase_m = np.random.default_rng(seed).uniform(0, 2 * math.pi, len(modes))
    t_s = np.linspace(0.0, 1.0, samples + 1)  # s/S
    y_k, length_k, row_i = row_rest_lengths(lat)
    pos = X.copy()
    for k, (y, S) in enumerate(zip(y_k, length_k, strict=True)):
        sel = row_i == k
        if S <= lam:
            pos[sel, 0] *= lam / L
            continue
        shape_s = sum(A * math.exp(-y / ell) * np.sin(2 * math.pi * m * t_s + ph)
                      for (m, A, ell), ph in zip(modes, phase_m, strict=True))

        def advance(c, shape_s=shape_s, S=S):  # ∫cos θ ds − λ (trapezoid), for c or an array
            return S * np.trapezoid(np.cos(np.multiply.outer(c, shape_s)), t_s, axis=-1) - lam

        # ∫cos θ falls from S at c = 0: bracket its first crossing of λ
        c_grid = np.linspace(0.0, 20.0 / max(np.abs(shape_s).max(), 1e-300), 401)
        falls = np.nonzero(advance(c_grid) <= 0)[0]
        if len(falls) == 0:
            raise InputError(f"modes {modes!r} cannot fold row y = {y:.4g} (length {S:.4g}) "
                             f"into the period {lam:.4g}")
        c = brentq(advance, c_grid[falls[0] - 1], c_grid[falls[0]], xtol=1e-13)
        theta_s = c * shape_s
        ds = S / samples
        x_s = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(theta_s[1:]) + np.cos(theta_s[:-1])))
                              * ds])
        z_s = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(theta_s[1:]) + np.sin(theta_s[:-1])))
                              * ds])
        z_s -= t_s * z_s[-1]  # periodic in z
        t_i = X[sel, 0] / L
        theta_i = np.interp(t_i, t_s, theta_s)
        pos[sel, 0] = np.interp(t_i, t_s, x_s) - X[sel, 2] * np.sin(theta_i)
        pos[sel, 2] = np.interp(t_i, t_s, z_s) + X[sel, 2] * np.cos(theta_i)
    return pos


def _cell(spec: SheetSpec, X_i3: np.ndarray) -> np.ndarray:
    """The cell: cell[0,0] = λ for an x-periodic strip; y and z lengths only enclose the sheet."""
    span = np.ptp(X_i3, axis=0) + 10 * spec.a
    width = max(span[1], span[2])
    if spec.geometry == "cylinder":
        d = spec.material_length / math.pi + 10 * spec.a
        return np.diag([d, d, span[1]])
    length = spec.period if spec.period is not None else span[0]
    return np.diag([length, width, width])


def make_sheet(spec: SheetSpec, metric: Metric | dict, K: float = 1.0, noise: float = 1e-3,
               seed: int | None = 0, start: str = "flat") -> Atoms:
    """Atoms for ``spec`` with a :class:`~aseleaf.calculator.LeafCalculator` attached.

    ``start``: ``"flat"`` (:func:`flat_positions`) or, for cylinders, ``"taper"``
    (:func:`taper_positions`).
    """
    from .calculator import LeafCalculator

    if start not in STARTS:
        raise InputError(f"start must be one of {', '.join(map(repr, STARTS))}, not {start!r}")
    calc = LeafCalculator(sheet=spec.todict(), metric=from_dict(metric).todict(), K=K)
    lat = calc.lattice
    positions = (taper_positions(lat, noise=noise, seed=seed) if start == "taper"
                 else flat_positions(spec, lat.material_i3, noise=noise, seed=seed))
    atoms = Atoms(
        symbols=["C"] * len(lat.material_i3),
        positions=positions,
        cell=_cell(spec, lat.material_i3),
        pbc=[spec.geometry == "strip" and spec.period is not None, False, False],
        tags=lat.layer_i,
    )
    atoms.set_array("material", lat.material_i3)
    atoms.calc = calc
    return atoms


def strip(nx: int, ny: int, metric: Metric | dict | str, period: float | None = None,
          layers: int = 2, origin: str = "center", a: float = 1.0, K: float = 1.0,
          noise: float = 1e-3, seed: int | None = 0) -> Atoms:
    """A strip nx atoms long, ny rows wide, ``layers`` layers thick (Sec. III).

    With ``period`` the strip is x-periodic and cell[0,0] = period = λ, so the
    material length L = nx·a is held at the horizontal distance λ
    (Eq. `constraint2`); without it the ends are free. ``origin`` says where
    material y = 0 sits: ``"center"`` (the centre line, Eq. `center`) or
    ``"edge"`` (the lowest row). Positions start flat with seeded z-noise of
    amplitude ``noise``·a; the calculator is attached.
    """
    if isinstance(metric, str):
        from .metric import parse

        metric = parse(metric)
    spec = SheetSpec(nx=nx, ny=ny, layers=layers, geometry="strip",
                     period=None if period is None else period, origin=origin, a=a)
    return make_sheet(spec, metric, K=K, noise=noise, seed=seed)


def cylinder(nx: int, ny: int, metric: Metric | dict | str, layers: int = 2,
             origin: str = "edge", a: float = 1.0, K: float = 1.0, noise: float = 1e-3,
             seed: int | None = 0, start: str = "cylinder") -> Atoms:
    """The sheet closed on itself in x: circumference nx·a, radius R∞ = nx·a/2π (Sec. II).

    The last column is bonded to the first (no periodic cell); the axis is z
    and material y runs along it. With ``origin="edge"`` y = 0 is the rim
    where Eq. `G-B6` takes ∂√g_xx/∂y. ``start="cylinder"`` starts on the
    cylinder of radius R∞; ``start="taper"`` on the surface of revolution of
    radius ≈ R∞√g_xx(y) (:func:`taper_positions`), which long sheets need: on
    the cylinder their narrow end starts stretched many times its rest length.
    """
    if start not in ("cylinder", "taper"):
        raise InputError(f"a cylinder's start must be 'cylinder' or 'taper', not {start!r}")
    if isinstance(metric, str):
        from .metric import parse

        metric = parse(metric)
    spec = SheetSpec(nx=nx, ny=ny, layers=layers, geometry="cylinder", origin=origin, a=a)
    return make_sheet(spec, metric, K=K, noise=noise, seed=seed,
                      start="taper" if start == "taper" else "flat")
