"""Starting shapes: one registry, read by the sheet builders, :func:`aseleaf.relax` and configs.

The landscape of a strongly non-flat metric has many minima, and where a
relaxation starts decides which one it finds. Each start is a function
``(atoms, **options) -> positions_i3`` of a sheet built by
:func:`aseleaf.strip` or :func:`aseleaf.cylinder` (its calculator's lattice
gives the material coordinates and rest lengths, ``atoms.cell[0, 0]`` the
period); its options and their defaults are its keyword arguments.

=========  ============================  =============================================
name       applies to                    shape
=========  ============================  =============================================
flat       every sheet                   flat (a strip compressed into its period, a
                                         cylinder rolled at radius R∞), z-noise
analytic   x-periodic strips, √g_xx(y)   Eq. `vectors` of Sec. VIII, the metric
                                         linearised on the centre line
taper      cylinders, √g_xx(y)           the surface of revolution nearest the metric
waves      x-periodic strips             every row at its rest length, folded in waves
elastica   x-periodic strips, √g_xx      Eq. `VAR4`'s Euler–Lagrange solution (Sec. XI),
           linear in y                   e.g. one long wave over a long strip
refine     x-periodic strips             a relaxed strip 1/f the size (``coarse=``)
                                         scaled up f times: coarse to fine
=========  ============================  =============================================

Seeded noise: ``noise`` is an amplitude in units of a, drawn from
``numpy.random.default_rng(seed)``; the builders pass ``noise=0`` (the ideal
shape, as :mod:`ase.build` does; ``atoms.rattle`` is the ASE way to add
noise), :func:`aseleaf.relax` and configs 1e-3 (so a flat sheet can leave its
plane). A metric that depends on x has only the flat and waves starts.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from ase import Atoms

from .errors import InputError
from .kernels.grid import unwrap
from .lattice import Lattice, SheetSpec, material_positions, row_rest_lengths
from .metric import Metric, from_dict, y_profile

__all__ = ["Start", "STARTS", "INITIALS", "names", "positions", "problems",
           "flat", "analytic", "taper", "waves", "elastica", "refine", "taper_profile"]


@dataclass(frozen=True)
class Start:
    """A registered starting shape: its function and where it applies."""

    name: str
    function: Callable[..., np.ndarray]
    geometry: str | None      # "strip" or "cylinder"; None: both
    needs_period: bool        # an x-periodic strip
    needs_y_metric: bool      # √g_xx of y alone, g_xy = 0, g_yy = 1
    summary: str
    #: (spec, metric) -> further reasons it cannot start that sheet, once the above hold
    check: Callable[[SheetSpec, Metric | dict], list[str]] | None = None

    @property
    def options(self) -> dict[str, Any]:
        """The start's options and their defaults."""
        return {p.name: p.default for p in inspect.signature(self.function).parameters.values()
                if p.kind is p.KEYWORD_ONLY}

    def problems(self, spec: SheetSpec, metric: Metric | dict, options: dict[str, Any]
                 ) -> list[str]:
        """Why this start cannot be used for ``spec`` and ``metric`` (empty when it can)."""
        out = [f"the {self.name!r} start has no option {key!r}; its options are "
               f"{', '.join(self.options) or 'none'}" for key in sorted(set(options)
                                                                        - set(self.options))]
        where = ("x-periodic strips (give a period)" if self.needs_period
                 else f"{self.geometry}s" if self.geometry else "")
        if self.geometry is not None and spec.geometry != self.geometry or (
                self.needs_period and spec.period is None):
            out.append(f"the {self.name!r} start is for {where}, not this {spec.geometry}; "
                       f"starts for it: {', '.join(applicable(spec, metric))}")
        if self.needs_y_metric:
            try:
                y_profile(from_dict(metric))
            except InputError as exc:
                out.append(f"the {self.name!r} start needs √g_xx of y alone ({exc}); starts "
                           f"for this metric: {', '.join(applicable(spec, metric))}")
                return out
        if self.check is not None and not out:
            out += [f"the {self.name!r} start {p}; starts for this sheet: "
                    f"{', '.join(applicable(spec, metric))}" for p in self.check(spec, metric)]
        return out


def _kick(n: int, noise: float, seed: int | None) -> np.ndarray:
    """Seeded normal noise of amplitude ``noise`` per atom (zeros when noise = 0)."""
    if noise == 0:
        return np.zeros(n)
    return noise * np.random.default_rng(seed).standard_normal(n)


def _lattice(atoms: Atoms) -> Lattice:
    lat = getattr(getattr(atoms, "calc", None), "lattice", None)
    if not isinstance(lat, Lattice):
        raise InputError("a starting shape needs Atoms from aseleaf.strip, cylinder or load "
                         "(with its LeafCalculator attached)")
    return lat


def flat(atoms: Atoms, *, noise: float = 1e-3, seed: int | None = 0) -> np.ndarray:
    """The flat sheet, with seeded z-noise of amplitude ``noise``·a.

    An x-periodic strip is compressed uniformly in x into its period
    λ = ``atoms.cell[0, 0]``; a cylinder is rolled onto the circle of
    circumference nx·a (radius R∞ = nx·a/2π) about the z axis, material y
    along the axis and the noise radial.
    """
    lat = _lattice(atoms)
    spec, X = lat.spec, lat.material_i3
    kick_i = _kick(len(X), noise * spec.a, seed)
    if spec.geometry == "cylinder":
        R_inf = spec.material_length / (2 * math.pi)
        phi_i = X[:, 0] / R_inf
        r_i = R_inf + X[:, 2] + kick_i
        return np.column_stack([r_i * np.cos(phi_i), r_i * np.sin(phi_i), X[:, 1]])
    pos = X.copy()
    if atoms.pbc[0]:
        pos[:, 0] *= float(atoms.cell[0, 0]) / spec.material_length
    pos[:, 2] += kick_i
    return pos


def analytic(atoms: Atoms, *, n_periods: int | None = None) -> np.ndarray:
    """Eq. `vectors` (Sec. VIII) for an x-periodic strip under a metric √g_xx(y).

    Sec. VIII solves the linear metric √g_xx = √g_xx(0)(1 − y/R); any other
    √g_xx(y) is linearised on the centre line y = 0,

    .. math:: \\sqrt{g_{xx}}(y) \\approx s_0 + s_0' y,\\quad R = -s_0/s_0',
              \\quad \\sqrt{g_0} = s_0 L/\\lambda,

    so a row at y starts with length s_0(1 − y/R)·L instead of its rest
    length √g_xx(y)·L: a relative error of |√g_xx(y) − s_0 − s_0'y|/√g_xx(y),
    zero for a linear metric and O(w²|∂²√g_xx/∂y²|/8√g_xx) over a strip of
    width w; the relaxation removes it. R is adjusted (by less than half a
    period) so that a whole number of periods fits the cell, keeping the start
    periodic; ``n_periods`` forces that number (1: one long wave over a long
    strip).
    """
    from .analytic import strip_positions, theta_period

    lat = _lattice(atoms)
    spec = lat.spec
    prof = y_profile(from_dict(atoms.calc.parameters["metric"]))
    s0, ds0 = float(prof.sqrt_gxx(np.array(0.0))), float(prof.dsqrt_gxx(np.array(0.0)))
    lam = float(atoms.cell[0, 0])
    sqrt_g0 = s0 * spec.material_length / lam
    if not (sqrt_g0 > 1 and ds0 < 0):
        raise InputError(f"the analytic start needs a strip compressed into its period "
                         f"(√g0 = √g_xx(0)·L/λ = {sqrt_g0:.4g} must exceed 1) and √g_xx falling "
                         f"with y (∂√g_xx/∂y = {ds0:.4g} at y = 0)")
    R = -s0 / ds0
    arc, Theta = s0 * spec.material_length, theta_period(sqrt_g0)
    if n_periods is None:
        n_periods = max(1, round(arc / (R * Theta)))
    if isinstance(n_periods, bool) or not isinstance(n_periods, int) or n_periods < 1:
        raise InputError(f"n_periods must be a positive integer, got {n_periods!r}")
    X = lat.material_i3.copy()
    X[:, 0] *= s0
    return strip_positions(X, sqrt_g0, arc / (n_periods * Theta))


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


def taper(atoms: Atoms, *, noise: float = 1e-3, seed: int | None = 0) -> np.ndarray:
    """A cylinder on the surface of revolution of :func:`taper_profile` (Sec. II).

    An atom at material (x, y, Z) sits at angle 2πx/(nx·a) on the meridian
    point of its row, moved by Z along the meridian's normal, with seeded
    radial noise of amplitude ``noise``·a to let it buckle.
    """
    lat = _lattice(atoms)
    p = taper_profile(lat)
    X, k = lat.material_i3, p["row_i"]
    t_i2 = p["tangent"][k]
    kick_i = _kick(len(X), noise * lat.spec.a, seed)
    r_i = p["r"][k] + X[:, 2] * t_i2[:, 1] + kick_i   # normal (n_r, n_z) = (dz, −dr)/dy
    z_i = p["z"][k] - X[:, 2] * t_i2[:, 0]
    phi_i = X[:, 0] * (2 * math.pi / lat.spec.material_length)
    return np.column_stack([r_i * np.cos(phi_i), r_i * np.sin(phi_i), z_i])


def _check_modes(modes) -> list[tuple[int, float, float]]:
    try:
        modes = [(int(m), float(A), float(ell)) for m, A, ell in modes]
    except (TypeError, ValueError):
        raise InputError(f"modes must be (m, A, ℓ) triples, got {modes!r}") from None
    if not modes or any(m < 1 or not (A > 0 and ell > 0) for m, A, ell in modes):
        raise InputError(f"modes must be (m ≥ 1, A > 0, ℓ > 0) triples, got {modes!r}")
    return modes


def _fold(y: float, S: float, lam: float, modes, phase_m, t_s: np.ndarray):
    """Tangent angle θ(s), x(s), z(s) of one row of length S folded into the period λ."""
    from scipy.optimize import brentq

    shape_s = sum(A * math.exp(-y / ell) * np.sin(2 * math.pi * m * t_s + ph)
                  for (m, A, ell), ph in zip(modes, phase_m, strict=True))

    def advance(c):  # ∫cos θ ds − λ (trapezoid), for c or an array of c
        return S * np.trapezoid(np.cos(np.multiply.outer(c, shape_s)), t_s, axis=-1) - lam

    # ∫cos θ falls from S at c = 0: bracket its first crossing of λ
    c_grid = np.linspace(0.0, 20.0 / max(np.abs(shape_s).max(), 1e-300), 401)
    falls = np.nonzero(advance(c_grid) <= 0)[0]
    if len(falls) == 0:
        raise InputError(f"modes {modes!r} cannot fold row y = {y:.4g} (length {S:.4g}) "
                         f"into the period {lam:.4g}")
    theta_s = brentq(advance, c_grid[falls[0] - 1], c_grid[falls[0]], xtol=1e-13) * shape_s
    ds = S * (t_s[1] - t_s[0])
    x_s = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(theta_s[1:]) + np.cos(theta_s[:-1])))
                          * ds])
    z_s = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(theta_s[1:]) + np.sin(theta_s[:-1])))
                          * ds])
    return theta_s, x_s, z_s - t_s * z_s[-1]  # periodic in z


def waves(atoms: Atoms, *, modes=((2, 1.0, math.inf),), seed: int | None = 0,
          noise: float = 0.0, samples: int = 4096) -> np.ndarray:
    """An x-periodic strip with every row as long as its rest length, folded in waves.

    ``modes`` is a sequence of (m, A, ℓ): m waves per period with weight
    A·e^(−y/ℓ) at material y (ℓ = inf: the same weight across the sheet).
    Row y, of rest length S(y) > λ (:func:`aseleaf.lattice.row_rest_lengths`),
    is laid on the curve of arclength s ∈ [0, S] whose tangent angle is

    .. math:: \\theta(s) = c_y \\sum_m A_m e^{-y/\\ell_m} \\sin(2\\pi m s/S + \\varphi_m),

    c_y > 0 chosen so that the curve advances by exactly λ over its length
    (∫cos θ ds = λ), any drift in z over the period taken out linearly; its
    atoms are spaced evenly in s and the layers sit along the normal. The
    curvature θ′ is smooth and bounded (c_y·Σ 2πmA/S), so even a row many times
    longer than λ folds into round waves, not cusps. Rows no longer than λ lie
    flat. The phases φ_m are drawn from ``seed``, as is z-noise of amplitude
    ``noise``·a. This lets a sheet whose edge is far longer than its period
    (Fig. `Membrane_setup`) start with its rows at rest instead of crushed.
    """
    lat = _lattice(atoms)
    spec, X = lat.spec, lat.material_i3
    if not atoms.pbc[0]:
        raise InputError("a wave start is for x-periodic strips (give a period)")
    modes = _check_modes(modes)
    lam, L = float(atoms.cell[0, 0]), spec.material_length
    phase_m = np.random.default_rng(seed).uniform(0, 2 * math.pi, len(modes))
    t_s = np.linspace(0.0, 1.0, int(samples) + 1)  # s/S
    y_k, length_k, row_i = row_rest_lengths(lat)
    pos = X.copy()
    for k, (y, S) in enumerate(zip(y_k, length_k, strict=True)):
        sel = row_i == k
        if S <= lam:
            pos[sel, 0] *= lam / L
            continue
        theta_s, x_s, z_s = _fold(y, S, lam, modes, phase_m, t_s)
        t_i = X[sel, 0] / L
        theta_i = np.interp(t_i, t_s, theta_s)
        pos[sel, 0] = np.interp(t_i, t_s, x_s) - X[sel, 2] * np.sin(theta_i)
        pos[sel, 2] = np.interp(t_i, t_s, z_s) + X[sel, 2] * np.cos(theta_i)
    pos[:, 2] += _kick(len(X), noise * spec.a, seed)
    return pos


def _centre_line(spec: SheetSpec, metric: Metric | dict, lam: float) -> tuple[float, float,
                                                                            float]:
    """(s0, ∂√g_xx/∂y, √g0 = s0·L/λ) of √g_xx(y) on the line y = 0 of a strip of period λ."""
    prof = y_profile(from_dict(metric))
    s0, ds0 = float(prof.sqrt_gxx(np.array(0.0))), float(prof.dsqrt_gxx(np.array(0.0)))
    return s0, ds0, s0 * spec.material_length / lam


#: how far √g_xx may depart from linear in y, relative to √g_xx(0), for the elastica start
LINEAR_TOL = 1e-9


def _elastica_problems(spec: SheetSpec, metric: Metric | dict) -> list[str]:
    """Why Eq. `VAR4` does not describe this strip: √g_xx not linear in y, or not compressed."""
    from dataclasses import replace

    from .lattice import material_positions

    s0, ds0, sqrt_g0 = _centre_line(spec, metric, float(spec.period))
    out = []
    if not (sqrt_g0 > 1 and ds0 < 0):
        out.append(f"needs a strip compressed into its period (√g0 = √g_xx(0)·L/λ = "
                   f"{sqrt_g0:.4g} must exceed 1) and √g_xx falling with y (∂√g_xx/∂y = "
                   f"{ds0:.4g} at y = 0)")
    y_r = np.unique(material_positions(replace(spec, nx=3))[0][:, 1])
    off = np.abs(y_profile(from_dict(metric)).sqrt_gxx(y_r) - (s0 + ds0 * y_r)).max()
    if not off <= LINEAR_TOL * abs(s0):
        out.append(f"solves Eq. VAR4, which holds for √g_xx linear in y (√g_xx(0)(1 − y/R)); "
                   f"this metric departs from its tangent at y = 0 by {off:.3g} over the "
                   "strip (the 'analytic' start linearises it)")
    return out


def elastica(atoms: Atoms, *, waves: int | None = None) -> np.ndarray:
    """Eq. `VAR4`'s Euler–Lagrange solution (Sec. XI) on an x-periodic strip, √g_xx linear.

    For √g_xx = s0(1 − y/R) (Eq. `linear_metric`; R = −s0/∂√g_xx(0)/∂y) and a
    strip of material length L held at period λ, the centre line has arc
    length s0·L, turns through θ = s0·L/R and is compressed by
    √g0 = s0·L/λ. The solution of period θf = s0·L/(R·``waves``) at that √g0
    (:func:`aseleaf.elastica.solve_period`) is laid on the lattice,
    u = l(θ) + r̂2 y + r̂3 z with θ = s0·x/R (Eq. `uform2`,
    :func:`aseleaf.shape.frame_positions`). ``waves`` = 1 is one long wave over
    the whole strip; the default is the number of analytic periods the strip
    holds (θ/Θ rounded, Θ = 2π/|α|), one wave each. No noise: the solution
    leaves the plane. The bending and torsion coefficients are the two-layer
    lattice's, C1:C2 = 2:3. A wave longer than one analytic period is reached by
    continuation along the branch, which takes minutes for six periods.
    """
    from . import elastica as el
    from .analytic import theta_period
    from .shape import frame_positions

    lat = _lattice(atoms)
    spec = lat.spec
    lam = float(atoms.cell[0, 0])
    s0, ds0, sqrt_g0 = _centre_line(spec, atoms.calc.parameters["metric"], lam)
    R = -s0 / ds0
    theta = s0 * spec.material_length / R
    if waves is None:
        waves = max(1, round(theta / theta_period(sqrt_g0)))
    if isinstance(waves, bool) or not isinstance(waves, int) or waves < 1:
        raise InputError(f"waves must be a positive integer, got {waves!r}")
    try:
        sol = el.solve_period(sqrt_g0, theta / waves)
    except el.ShootingError as exc:
        raise InputError(f"no Euler-Lagrange solution of period θf = {theta / waves:.6g} at "
                         f"√g0 = {sqrt_g0:.6g} ({waves} waves): {exc}") from None
    X = lat.material_i3.copy()
    X[:, 0] *= s0
    return frame_positions(X, R, lambda th: sol.frame(th, R))


def _row_interpolator(spec: SheetSpec, pos_krc3: np.ndarray, cellx: float):
    """f(x, y) → mid-surface point and each layer's offset from it, linear in the rows.

    ``pos_krc3`` are the strip's positions unwrapped along its rows; x, y are
    material coordinates of its mid-surface. Along a row the interpolation is
    linear in material x (column c at (c + (r mod 2)/2)·a, the next period
    one cell vector on); between rows linear in y, extrapolated past the
    first and last rows, so a linear field is reproduced exactly.
    """
    nx, ny, a = spec.nx, spec.ny, spec.a
    mid_rc3 = pos_krc3.mean(axis=0)
    fields = [(mid_rc3, 1.0)] + [(p_rc3 - mid_rc3, 0.0) for p_rc3 in pos_krc3]
    y_r = material_positions(spec)[0].reshape(spec.layers, ny, nx, 3)[:, :, 0, 1].mean(axis=0)
    wrap_3 = np.array([cellx, 0.0, 0.0])

    def along(field_rc3, r_p, x_p, shift):
        cc = x_p / a - 0.5 * (r_p % 2)
        w = np.floor(cc / nx)
        cc = cc - w * nx
        c0 = np.minimum(np.floor(cc).astype(np.int64), nx - 1)
        t = (cc - c0)[:, None]
        c1 = (c0 + 1) % nx
        right = field_rc3[r_p, c1] + (shift * (c1 == 0))[:, None] * wrap_3
        return (1 - t) * field_rc3[r_p, c0] + t * right + (shift * w)[:, None] * wrap_3

    def at(x_p, y_p):
        rr = (y_p - y_r[0]) / (y_r[1] - y_r[0]) if ny > 1 else np.zeros_like(y_p)
        r0 = np.clip(np.floor(rr).astype(np.int64), 0, max(ny - 2, 0))
        r1 = np.minimum(r0 + 1, ny - 1)
        t = (rr - r0)[:, None]
        out = []
        for field, shift in fields:
            f0, f1 = along(field, r0, x_p, shift), along(field, r1, x_p, shift)
            out.append((1 - t) * f0 + t * f1)
        return out

    return at


def refine(atoms: Atoms, *, coarse: Atoms | str | None = None) -> np.ndarray:
    """A strip f times larger than a relaxed one, started on its shape scaled up by f.

    ``coarse`` (Atoms from :func:`aseleaf.strip` or :func:`aseleaf.load`, or
    a trajectory's path) is an x-periodic strip with the same layers and
    nx, ny both 1/f of this sheet's. Its mid-surface is interpolated at
    material (x/f, y/f) and scaled by f (x by λ/λ_coarse, so the period
    fits), and each layer is laid at its offset from the mid-surface, unscaled. For a
    metric whose lengths scale with the sheet (decay lengths × f), the
    coarse sheet's stretching and bending are carried over: this is the
    coarse-to-fine start for a sheet too large to relax from scratch.
    """
    if coarse is None:
        raise InputError("the 'refine' start needs coarse=: a relaxed x-periodic strip "
                         "(Atoms or a trajectory path) 1/f the size of this one")
    if not isinstance(coarse, Atoms):
        from .io import load

        coarse = load(coarse)
    lat, clat = _lattice(atoms), _lattice(coarse)
    spec, cs = lat.spec, clat.spec
    f = spec.nx / cs.nx
    bad = [why for ok, why in (
        (spec.geometry == cs.geometry == "strip" and atoms.pbc[0] and coarse.pbc[0],
         "both sheets must be x-periodic strips"),
        (spec.layers == cs.layers, f"layers differ ({cs.layers} coarse, {spec.layers} here)"),
        (f >= 1 and abs(spec.ny / cs.ny - f) < 1e-12 and spec.a == cs.a,
         f"this sheet ({spec.nx} × {spec.ny}) must be f ≥ 1 times the coarse one "
         f"({cs.nx} × {cs.ny}) in nx and ny alike"),
        (spec.origin == cs.origin, f"origins differ ({cs.origin!r}, {spec.origin!r})"))
        if not ok]
    if bad:
        raise InputError("cannot refine: " + "; ".join(bad))
    cellx = float(coarse.cell[0, 0])
    pos = np.empty((len(coarse), 3))
    unwrap(np.ascontiguousarray(coarse.positions, dtype=float), np.asarray(
        coarse.cell[0], dtype=float), cs.nx, cs.ny, cs.layers, pos)
    at = _row_interpolator(cs, pos.reshape(cs.layers, cs.ny, cs.nx, 3), cellx)
    X_krc3 = lat.material_i3.reshape(spec.layers, spec.ny, spec.nx, 3)
    x_p = X_krc3[0, :, :, 0].reshape(-1)
    y_p = X_krc3[:, :, :, 1].mean(axis=0).reshape(-1)
    mid_p3, *offset_kp3 = at(x_p / f, y_p / f)
    mid_p3 *= f
    mid_p3[:, 0] *= float(atoms.cell[0, 0]) / (f * cellx)
    return (mid_p3[None] + np.stack(offset_kp3)).reshape(-1, 3)


STARTS: dict[str, Start] = {s.name: s for s in (
    Start("flat", flat, None, False, False, "flat, z-noise (a cylinder rolled at R∞)"),
    Start("analytic", analytic, "strip", True, True, "Eq. vectors of Sec. VIII"),
    Start("taper", taper, "cylinder", False, True, "surface of revolution nearest the metric"),
    Start("waves", waves, "strip", True, False, "rows at rest length, folded in waves"),
    Start("elastica", elastica, "strip", True, True, "Euler-Lagrange solution of Eq. VAR4",
          check=_elastica_problems),
    Start("refine", refine, "strip", True, False, "a relaxed strip 1/f the size, scaled up"),
)}


#: what ``relax(initial=...)`` and a config's ``relax.initial`` may name (or a trajectory):
#: "current" (the positions as given) and the shapes above
INITIALS = ("current", *STARTS)


def names() -> list[str]:
    return list(STARTS)


def get(name: str) -> Start:
    """The registered start ``name``; an :class:`InputError` listing them otherwise."""
    if not isinstance(name, str) or name not in STARTS:
        raise InputError(f"unknown start {name!r}; valid starts are {', '.join(STARTS)}")
    return STARTS[name]


def applicable(spec: SheetSpec, metric: Metric | dict) -> list[str]:
    """The starts that apply to a sheet ``spec`` under ``metric``."""
    out = []
    for s in STARTS.values():
        if (s.geometry in (None, spec.geometry) and not (s.needs_period and spec.period is None)):
            try:
                if s.needs_y_metric:
                    y_profile(from_dict(metric))
            except InputError:
                continue
            if s.check is None or not s.check(spec, metric):
                out.append(s.name)
    return out


def problems(name: str, spec: SheetSpec, metric: Metric | dict,
             options: dict[str, Any] | None = None) -> list[str]:
    """Why start ``name`` with ``options`` cannot start ``spec`` (empty when it can)."""
    if not isinstance(name, str) or name not in STARTS:
        return [f"unknown start {name!r}; valid starts are {', '.join(STARTS)}"]
    return STARTS[name].problems(spec, metric, options or {})


def positions(atoms: Atoms, name: str, **options) -> np.ndarray:
    """Positions (N, 3) of start ``name`` for ``atoms``'s sheet; options as the start takes.

    Options the start does not take are an error, except ``noise`` and
    ``seed``, which are dropped for a start that draws nothing at random
    (so :func:`aseleaf.relax` can pass its seed and noise to every start).
    """
    start = get(name)
    lat = _lattice(atoms)
    known = start.options
    for key in ("noise", "seed"):
        if key not in known:
            options.pop(key, None)
    spec = lat.spec
    if spec.geometry == "strip" and atoms.pbc[0]:
        from dataclasses import replace

        spec = replace(spec, period=float(atoms.cell[0, 0]))
    bad = start.problems(spec, atoms.calc.parameters["metric"], options)
    if bad:
        raise InputError("; ".join(bad))
    return start.function(atoms, **options)
