"""The paper's L/λ = 4/3 strip three ways (Fig. `strip_comparison`, Sec. XI).

* the analytic approximation, Eq. `vectors` with Eq. `dominant`'s energy;
* the Euler–Lagrange solution of Eq. `VAR4` by shooting;
* direct minimisation of Eq. `energy2` on the two-layer lattice.

All three share one strip: L = 200 a, 12 rows (w = 11√(3/4) a), two layers
(t² = 2a²/3), √g_xx = 1 − y/R with R = 200/π, held at period λ = 150.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import analytic, continuum, elastica, starts
from .lattice import ROW
from .metric import Linear
from .shape import frame_positions
from .sheet import strip

__all__ = ["PaperStrip", "PAPER", "analytic_energy", "euler_lagrange", "sheet",
           "el_positions", "centre_curve", "compare"]


@dataclass(frozen=True)
class PaperStrip:
    """A strip of ``periods`` paper periods: L = 200·periods, λ = 150·periods.

    Parameters
    ----------
    periods : int
        Analytic periods along the strip (1 and 3 in Fig. `strip_comparison`).
    nx_per_period : int
        Atoms per row per period, L1 = 200.
    ny : int
        Rows (the paper's 12).
    sqrt_g0 : float
        √g0 = L/λ.

    Examples
    --------
    >>> print(PAPER.L, PAPER.period, PAPER.R)
    200.0 150.0 63.662
    """

    periods: int = 1
    nx_per_period: int = 200
    ny: int = 12
    sqrt_g0: float = 4 / 3

    @property
    def L(self) -> float:
        """The material length L, units of a."""
        return float(self.nx_per_period * self.periods)

    @property
    def period(self) -> float:
        """The x period λ = L/√g0."""
        return self.L / self.sqrt_g0

    @property
    def R(self) -> float:
        """R = L1/Θ with Θ = 2π/|α| the analytic θ-period: 200/π for √g0 = 4/3."""
        return self.nx_per_period / analytic.theta_period(self.sqrt_g0)

    @property
    def w(self) -> float:
        """The width w = (ny − 1)·√3/2."""
        return (self.ny - 1) * ROW

    @property
    def t(self) -> float:
        """The thickness t of two layers (:func:`aseleaf.continuum.two_layer_thickness`)."""
        return continuum.two_layer_thickness()


#: the strip of Fig. `strip_comparison`: 200 × 12 atoms, √g0 = 4/3, λ = 150
PAPER = PaperStrip()


def analytic_energy(s: PaperStrip = PAPER, n: int = 4001) -> float:
    """Eq. `dominant` for φ̇ = ω cos αθ, ψ̇ = ω sin αθ over the strip (paper: 1.3571 𝒦a³).

    Parameters
    ----------
    s : PaperStrip
        The strip (default :data:`PAPER`, the strip of Fig. `strip_comparison`).
    n : int
        Simpson points.

    Returns
    -------
    float
        The energy of the analytic shape, 𝒦a³.

    Examples
    --------
    >>> print(analytic_energy())
    1.3571
    """
    w, al = analytic.omega(s.sqrt_g0), analytic.alpha(analytic.omega(s.sqrt_g0))
    theta = np.linspace(0.0, s.periods * analytic.theta_period(s.sqrt_g0), n)
    return continuum.dominant_energy(w * np.cos(al * theta), w * np.sin(al * theta), theta,
                                     t=s.t, w=s.w, R=s.R)


def euler_lagrange(s: PaperStrip = PAPER, waves: int | None = None) -> elastica.Solution:
    """The Eq. `VAR4` solution whose one period spans the strip in ``waves`` waves.

    ``waves`` defaults to the strip's number of analytic periods (θf = 2π/|α|,
    1.3557 𝒦a³ per period for the paper's strip); ``waves=1`` is one long wave
    over the whole strip, θf = periods·2π/|α|, reached by continuation along
    the branch at fixed √g0.

    Parameters
    ----------
    s : PaperStrip
        The strip (default :data:`PAPER`, the strip of Fig. `strip_comparison`).
    waves : int, optional
        Waves along the strip.

    Returns
    -------
    aseleaf.elastica.Solution
        The solution of one wave.
    """
    theta_f = analytic.theta_period(s.sqrt_g0) * s.periods / (s.periods if waves is None
                                                               else waves)
    return elastica.solve_period(s.sqrt_g0, theta_f)


def sheet(s: PaperStrip = PAPER):
    """The lattice strip, calculator attached, positions flat.

    Parameters
    ----------
    s : PaperStrip
        The strip (default :data:`PAPER`, the strip of Fig. `strip_comparison`).

    Returns
    -------
    ase.Atoms
        L × ny × 2 atoms, √g_xx = 1 − y/R, period λ.
    """
    return strip(nx=int(s.L), ny=s.ny, metric=Linear(1.0, s.R), period=s.period)


def el_positions(atoms, sol: elastica.Solution, s: PaperStrip = PAPER) -> np.ndarray:
    """The Euler–Lagrange shape mapped onto the lattice, u = l + r̂2 y + r̂3 z (Eq. `uform2`).

    Parameters
    ----------
    atoms : ase.Atoms
        The strip of :func:`sheet` (its ``material`` array).
    sol : aseleaf.elastica.Solution
        The shape (:func:`euler_lagrange`).
    s : PaperStrip
        The strip (default :data:`PAPER`, the strip of Fig. `strip_comparison`).

    Returns
    -------
    numpy.ndarray
        (N, 3) positions.
    """
    return frame_positions(atoms.get_array("material"), s.R, lambda th: sol.frame(th, s.R))


def centre_curve(atoms, a: float = 1.0) -> np.ndarray:
    """Mean position of the atoms in each unit of material x (all rows, both layers).

    Every bin holds the same mix of rows, so the curve is smooth; it is the centre
    line up to O(w²/R) (the mean over y of the cross-section).

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with its ``material`` array.
    a : float
        The bin width in material x.

    Returns
    -------
    numpy.ndarray
        (nx, 3), one point per column.
    """
    X = atoms.get_array("material")
    col = np.floor(X[:, 0] / a + 1e-9).astype(int)
    order = np.unique(col)
    return np.array([atoms.positions[col == c].mean(axis=0) for c in order])


def compare(s: PaperStrip = PAPER, fmax: float = 1e-4, steps: int = 20_000,
            trajectory=None, progress: bool | None = False) -> dict[str, Any]:
    """The three energies of Fig. `strip_comparison`, with the lattice energy of each shape.

    Parameters
    ----------
    s : PaperStrip
        The strip (default :data:`PAPER`, the strip of Fig. `strip_comparison`).
    fmax, steps : float, int
        The direct relaxation's (FIRE) target and budget.
    trajectory : str or Path, optional
        Where the relaxation writes its frames.
    progress : bool, optional
        Show the relaxation's progress.

    Returns
    -------
    dict
        ``analytic_dominant``, ``euler_lagrange_dominant`` (one period),
        ``lattice_energy_of_*_shape``, ``direct`` (the relaxation's summary)
        and ``paper``, the paper's numbers; ``_atoms`` and ``_solution``.
    """
    from .relax import relax

    sol = euler_lagrange(s) if s.periods == 1 else None
    at = sheet(s)
    out: dict[str, Any] = {"L": s.L, "period": s.period, "R": s.R, "w": s.w,
                           "t": s.t, "n_atoms": len(at)}
    out["analytic_dominant"] = analytic_energy(s)
    if sol is not None:
        out["euler_lagrange_dominant"] = sol.energy(t=s.t, w=s.w, R=s.R)
        out["euler_lagrange_initial"] = {"u4": sol.u4, "phidot0": sol.phidot0, "px": sol.px}
        at.positions = el_positions(at, sol, s)
        out["lattice_energy_of_el_shape"] = float(at.get_potential_energy())
    at.positions = starts.analytic(at)
    out["lattice_energy_of_analytic_shape"] = float(at.get_potential_energy())
    r = relax(at, fmax=fmax, steps=steps, optimizer="FIRE", initial="current",
              trajectory=trajectory, progress=progress)
    out["direct"] = r.todict()
    out["direct"]["start"] = "analytic (Eq. vectors)"
    out["paper"] = {"analytic_dominant": 1.3571 * s.periods,
                    "euler_lagrange_dominant": 1.3557 * s.periods,
                    "direct": {1: 1.377, 3: 4.08}.get(s.periods)}
    out["_atoms"] = at
    out["_solution"] = sol
    return out


