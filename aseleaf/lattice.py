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
