"""Euler–Lagrange strips of minimum bending energy: Secs. X–XI, Eq. `VAR4`.

The state is y = (u4, ψ̇, φ̇, r̂1, r̂2) (9 numbers) with r̂3 = r̂1 × r̂2 and the
Lagrange multiplier p = (p_x, 0, 0).  Internally two quadratures ride along:
l = ∫ r̂1 dθ (the centre line for R = 1) and e = ∫ (C1/2 φ̇² + C2/2 ψ̇²) dθ
(Eq. `MIN1`), making 13 numbers.

Periodic solutions (Sec. X).  With p ∥ x̂ Eq. `VAR4` is reversible:

    𝓡 : (u4, ψ̇, φ̇, r̂1, r̂2)(θ) ↦ (u4, −ψ̇, φ̇, S r̂1, −S r̂2)(−θ),  S = diag(1, −1, −1),

which is the parity of Eq. `vectors` (φ̇, u4 even, ψ̇ odd).  The start
ψ̇ = 0, r̂1 = x̂, r̂2 = ŷ lies on Fix 𝓡, so a solution that meets Fix 𝓡 again at
the first zero θh of ψ̇ (i.e. r̂1(θh) ∥ x̂) is periodic with period θf = 2θh,
and l^y, l^z vanish at θf automatically.  Rotation about x̂ is a symmetry; its
Noether charge J = −C1φ̇ r̂2ˣ + C2ψ̇ r̂1ˣ + (C1 + C2 + u4) r̂3ˣ is conserved and
odd under 𝓡, hence zero on these solutions.  At θh (ψ̇ = 0) J = 0 ties r̂2ˣ to
r̂3ˣ, so of the conditions {ψ̇ = 0, r̂2ˣ = 0, r̂3ˣ = 0, θh/lˣ(θh) = √g0} only
three are independent: with (u4(0), φ̇(0), p_x) this leaves a one-parameter
family at fixed √g0, parametrised by θf.  The four residuals are solved by
Gauss–Newton (consistent over-determined system), optionally split into
segments (multiple shooting) to tame the exponential growth of errors.

Along the √g0 = 4/3 branch, long periods become helices of torsion ±1/√(g0 − 1)
(φ̇ = 0) joined by perversions at θ = 0, θf/2 (examples/elastica_branch.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .continuum import PAPER_R, PAPER_T, PAPER_W, strip_energy_scale
from .errors import InputError

__all__ = [
    "Solution",
    "rhs",
    "integrate",
    "analytic_initial_values",
    "shoot",
    "iter_continuation",
    "continuation",
    "solve_period",
    "ShootingError",
]

_NSTATE = 9  # u4, ψ̇, φ̇, r̂1, r̂2
_NAUG = 13  # + l (3) + e
_S = np.array([1.0, -1.0, -1.0])
_X0_FRAME = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])


class ShootingError(RuntimeError):
    """Shooting failed: no convergence, or the orbit found does not close when integrated."""


# --------------------------------------------------------------------------- equations


def rhs(theta: float, y: np.ndarray, px: float, C1: float, C2: float) -> np.ndarray:
    """Eq. `VAR4` for y = (u4, ψ̇, φ̇, r̂1, r̂2) and p = (p_x, 0, 0).

    u4' = p·r̂2 + (C1 − C2)φ̇ψ̇,  ψ̇' = u4φ̇/C2 + φ̇,
    φ̇' = [p·(r̂1×r̂2) − u4ψ̇]/C1 − ψ̇,  r̂1' = φ̇ r̂3 + r̂2,  r̂2' = ψ̇ r̂3 − r̂1.

    Parameters
    ----------
    theta : float
        The angle θ (the equations do not depend on it).
    y : numpy.ndarray
        The nine values (u4, ψ̇, φ̇, r̂1, r̂2).
    px : float
        The force p_x.
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).

    Returns
    -------
    numpy.ndarray
        dy/dθ.
    """
    return _rhs_aug(theta, np.concatenate([np.asarray(y, float)[:_NSTATE], np.zeros(4)]),
                    px, C1, C2)[:_NSTATE]


def _rhs_aug(theta: float, y: np.ndarray, px: float, C1: float, C2: float) -> np.ndarray:
    u4, psi, phi = y[0], y[1], y[2]
    r1, r2 = y[3:6], y[6:9]
    r3 = np.cross(r1, r2)
    out = np.empty(_NAUG)
    out[0] = px * r2[0] + (C1 - C2) * phi * psi
    out[1] = (u4 / C2 + 1.0) * phi
    out[2] = (px * r3[0] - u4 * psi) / C1 - psi
    out[3:6] = phi * r3 + r2
    out[6:9] = psi * r3 - r1
    out[9:12] = r1
    out[12] = 0.5 * C1 * phi**2 + 0.5 * C2 * psi**2
    return out


def _cross_matrix(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _jacobian(y: np.ndarray, px: float, C1: float, C2: float) -> tuple[np.ndarray, np.ndarray]:
    """∂f/∂y (13 × 9, the quadratures do not feed back) and ∂f/∂p_x (13,)."""
    u4, psi, phi = y[0], y[1], y[2]
    r1, r2 = y[3:6], y[6:9]
    r3 = np.cross(r1, r2)
    d3_dr1, d3_dr2 = -_cross_matrix(r2), _cross_matrix(r1)
    A = np.zeros((_NAUG, _NSTATE))
    A[0, 1], A[0, 2], A[0, 6] = (C1 - C2) * phi, (C1 - C2) * psi, px
    A[1, 0], A[1, 2] = phi / C2, u4 / C2 + 1.0
    A[2, 0], A[2, 1] = -psi / C1, -u4 / C1 - 1.0
    A[2, 3:6], A[2, 6:9] = px / C1 * d3_dr1[0], px / C1 * d3_dr2[0]
    A[3:6, 2] = r3
    A[3:6, 3:6] = phi * d3_dr1
    A[3:6, 6:9] = phi * d3_dr2 + np.eye(3)
    A[6:9, 1] = r3
    A[6:9, 3:6] = psi * d3_dr1 - np.eye(3)
    A[6:9, 6:9] = psi * d3_dr2
    A[9:12, 3:6] = np.eye(3)
    A[12, 1], A[12, 2] = C2 * psi, C1 * phi
    b = np.zeros(_NAUG)
    b[0], b[2] = r2[0], r3[0] / C1
    return A, b


def _rhs_stm(theta: float, Y: np.ndarray, px: float, C1: float, C2: float) -> np.ndarray:
    """State plus its sensitivities to the 9 initial values and p_x (13 × 10)."""
    y, P = Y[:_NAUG], Y[_NAUG:].reshape(_NAUG, _NSTATE + 1)
    A, b = _jacobian(y, px, C1, C2)
    dP = A @ P[:_NSTATE]
    dP[:, -1] += b
    return np.concatenate([_rhs_aug(theta, y, px, C1, C2), dP.ravel()])


def _initial_state(u4: float, phidot0: float) -> np.ndarray:
    y0 = np.zeros(_NAUG)
    y0[0], y0[2], y0[3:9] = u4, phidot0, _X0_FRAME
    return y0


def _reflect(y: np.ndarray) -> np.ndarray:
    """𝓡 on the dynamical part: (u4, ψ̇, φ̇, r̂1, r̂2) ↦ (u4, −ψ̇, φ̇, S r̂1, −S r̂2)."""
    out = np.array(y, dtype=float, copy=True)
    S = _S.reshape((3,) + (1,) * (out.ndim - 1))
    out[1] = -out[1]
    out[3:6] *= S
    out[6:9] *= -S
    return out


def _check_C(C1: float, C2: float) -> None:
    if not (C1 > 0 and C2 > 0):
        raise InputError(f"C1 and C2 must be positive, got C1={C1!r}, C2={C2!r}")


# --------------------------------------------------------------------------- solutions


@dataclass
class Solution:
    """One period θ ∈ [0, θf] of a solution of Eq. `VAR4`, with dense output.

    ``nodes`` are the θ at which the dense-output pieces start (and θf).  A plain
    :func:`integrate` has one piece; a :func:`shoot` result has its ``segments``
    on [0, θf/2] and their mirror image 𝓡 on [θf/2, θf].  Lengths are for R = 1
    unless a method takes R.

    Attributes
    ----------
    u4, phidot0, px : float
        The initial values u4(0), φ̇(0) and the force p_x.
    C1, C2 : float
        The stiffnesses.
    theta_f : float
        The period θf.
    sqrt_g0 : float
        √g0 = θf/|l^x(θf)|.
    nodes : numpy.ndarray
        Where the dense-output pieces start, and θf.
    shooting_residual : float
        The residual of the shooting equations (NaN for :func:`integrate`).
    segments : int
        Shooting segments on [0, θf/2].
    continuity_defect : float
        The largest jump between segments.
    """

    u4: float
    phidot0: float
    px: float
    C1: float
    C2: float
    theta_f: float
    sqrt_g0: float
    nodes: np.ndarray = field(repr=False)
    _pieces: list = field(repr=False)
    shooting_residual: float = float("nan")
    segments: int = 1
    continuity_defect: float = 0.0
    _forward_end: np.ndarray | None = field(default=None, repr=False)

    # ---- dense output
    def state(self, theta_m: np.ndarray) -> np.ndarray:
        """(m, 13) = (u4, ψ̇, φ̇, r̂1, r̂2, l, e) at angles in [0, θf]."""
        theta_m = np.atleast_1d(np.asarray(theta_m, dtype=float))
        tol = 1e-9 * max(1.0, self.theta_f)
        if theta_m.size and (theta_m.min() < -tol or theta_m.max() > self.theta_f + tol):
            raise InputError(
                f"theta must lie in [0, theta_f={self.theta_f:.6g}], "
                f"got range [{theta_m.min():.6g}, {theta_m.max():.6g}]"
            )
        seg_m = np.clip(np.searchsorted(self.nodes, theta_m, side="right") - 1,
                        0, len(self._pieces) - 1)
        out_m13 = np.empty((theta_m.size, _NAUG))
        for k in np.unique(seg_m):
            sel = seg_m == k
            out_m13[sel] = self._pieces[k](theta_m[sel]).T
        return out_m13

    def frame(self, theta_m: np.ndarray, R: float = 1.0):
        """(l_m3, r2_m3, r3_m3) with l = R∫r̂1 dθ, for ``aseleaf.shape.frame_positions``.

        Angles outside [0, θf] are mapped periodically, the centre line advancing
        by l(θf) each period.
        """
        theta_m = np.atleast_1d(np.asarray(theta_m, dtype=float))
        turns_m = np.floor(theta_m / self.theta_f)
        y_m13 = self.state(np.clip(theta_m - turns_m * self.theta_f, 0.0, self.theta_f))
        l_end3 = self.state([self.theta_f])[0, 9:12]
        l_m3 = R * (y_m13[:, 9:12] + turns_m[:, None] * l_end3)
        r2_m3 = y_m13[:, 6:9]
        r3_m3 = np.cross(y_m13[:, 3:6], r2_m3)
        return l_m3, r2_m3, r3_m3

    def grid(self, n: int = 2001) -> np.ndarray:
        return np.linspace(0.0, self.theta_f, n)

    # ---- energies (Eq. MIN1 and Eq. dominant)
    def energy_min1(self) -> float:
        """Eq. `MIN1` over one period, ∫0^θf (C1/2 φ̇² + C2/2 ψ̇²) dθ."""
        return float(self.state([self.theta_f])[0, 12])

    def energy(self, t: float = PAPER_T, w: float = PAPER_W, R: float = PAPER_R) -> float:
        """Eq. `dominant` in 𝒦a³ for a strip of length L = Rθf: scale · E_MIN1."""
        return strip_energy_scale(t, w, R) * self.energy_min1()

    def length(self, R: float = PAPER_R) -> float:
        """Material length L = Rθf of one period."""
        return R * self.theta_f

    def wavelength(self, R: float = PAPER_R) -> float:
        """λ = L/√g0."""
        return self.length(R) / self.sqrt_g0

    def energy_per_length(
        self, t: float = PAPER_T, w: float = PAPER_W, R: float = PAPER_R
    ) -> float:
        """E/L in 𝒦a² (E of :meth:`energy`, L = Rθf)."""
        return self.energy(t, w, R) / self.length(R)

    # ---- conserved quantities
    def H(self, theta_m: np.ndarray) -> np.ndarray:
        """H = C1φ̇²/2 + C2ψ̇²/2 − p·r̂1 + u4, constant along solutions.

        docs/paper_notes.md, "The shooting numbers".
        """
        y = self.state(theta_m)
        return (0.5 * self.C1 * y[:, 2] ** 2 + 0.5 * self.C2 * y[:, 1] ** 2
                - self.px * y[:, 3] + y[:, 0])

    def J(self, theta_m: np.ndarray) -> np.ndarray:
        """Noether charge of rotations about x̂, J = −C1φ̇ r̂2ˣ + C2ψ̇ r̂1ˣ + (C1+C2+u4) r̂3ˣ."""
        y = self.state(theta_m)
        r3x = y[:, 4] * y[:, 8] - y[:, 5] * y[:, 7]
        return (-self.C1 * y[:, 2] * y[:, 6] + self.C2 * y[:, 1] * y[:, 3]
                + (self.C1 + self.C2 + y[:, 0]) * r3x)

    @property
    def H_drift(self) -> float:
        """max |H(θ) − H(0)| / |H(0)| on a fine grid of one period."""
        h = self.H(self.grid())
        return float(np.max(np.abs(h - h[0])) / max(abs(h[0]), 1e-300))

    # ---- diagnostics
    def periodicity_residuals(self) -> dict[str, float]:
        """r̂1(θf) − x̂, r̂2(θf) − ŷ, ψ̇(θf), l^y(θf), l^z(θf) (R = 1), φ̇ and u4 mismatch.

        Taken from a forward integration over the whole period (for shooting
        results, segment by segment from the nodes), so they show how well the
        computed orbit closes on itself.
        """
        y0 = self.state([0.0])[0]
        yf = self.state([self.theta_f])[0] if self._forward_end is None else self._forward_end
        d1, d2 = yf[3:6] - _X0_FRAME[:3], yf[6:9] - _X0_FRAME[3:]
        return {
            "r1_x": float(d1[0]), "r1_y": float(d1[1]), "r1_z": float(d1[2]),
            "r2_x": float(d2[0]), "r2_y": float(d2[1]), "r2_z": float(d2[2]),
            "psidot": float(yf[1]), "l_y": float(yf[10]), "l_z": float(yf[11]),
            "phidot": float(yf[2] - y0[2]), "u4": float(yf[0] - y0[0]),
        }

    @property
    def max_periodicity_residual(self) -> float:
        return float(max(abs(v) for v in self.periodicity_residuals().values()))

    def psidot_zeros(self, n: int = 4001) -> np.ndarray:
        """Interior sign changes of ψ̇ on (0, θf) (one, at θf/2, on the primary branch)."""
        th = np.linspace(0.0, self.theta_f, n)[1:-1]
        psi = self.state(th)[:, 1]
        k = np.nonzero(np.sign(psi[1:]) * np.sign(psi[:-1]) < 0)[0]
        return 0.5 * (th[k] + th[k + 1])

    def todict(self) -> dict:
        """JSON-friendly summary (no dense output)."""
        res = self.periodicity_residuals()
        return {
            "u4": self.u4, "phidot0": self.phidot0, "px": self.px,
            "C1": self.C1, "C2": self.C2, "theta_f": self.theta_f,
            "theta_f_over_pi": self.theta_f / math.pi, "sqrt_g0": self.sqrt_g0,
            "energy_min1": self.energy_min1(), "energy": self.energy(),
            "energy_per_length": self.energy_per_length(),
            "energy_200_over_L": self.energy() * 200.0 / self.length(),
            "wavelength": self.wavelength(), "H_drift": self.H_drift,
            "shooting_residual": self.shooting_residual, "segments": self.segments,
            "max_periodicity_residual": max(abs(v) for v in res.values()),
            "periodicity_residuals": res,
        }


def _solve(fun, span, y0, args, rtol, atol, **kw):
    sol = solve_ivp(fun, span, y0, method="DOP853", args=args, rtol=rtol, atol=atol, **kw)
    if sol.status < 0:
        raise ShootingError(f"integration failed on {span}: {sol.message}")
    return sol


def integrate(
    u4: float,
    phidot0: float,
    px: float,
    C1: float = 2.0,
    C2: float = 3.0,
    theta_max: float | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Solution:
    """Integrate Eq. `VAR4` from ψ̇ = 0, r̂1 = x̂, r̂2 = ŷ to the SECOND zero of ψ̇, θf.

    The first zero is θf/2 (docs/paper_notes.md, "The shooting numbers").
    √g0 = θf/|∫0^θf r̂1·x̂ dθ|.

    Parameters
    ----------
    u4, phidot0, px : float
        u4(0), φ̇(0) and the force p_x.
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).
    theta_max : float, optional
        How far to look for the zeros of ψ̇ (default 100).
    rtol, atol : float
        The integrator's tolerances.

    Returns
    -------
    Solution
        One period, θf the second zero of ψ̇.

    Raises
    ------
    InputError
        For bad stiffnesses, θ_max ≤ 0, or initial values with ψ̇'(0) = 0.
    ShootingError
        When ψ̇ has fewer than two zeros in (0, θ_max].
    """
    _check_C(C1, C2)
    theta_max = 100.0 if theta_max is None else float(theta_max)
    if not theta_max > 0:
        raise InputError(f"theta_max must be positive, got {theta_max!r}")
    s0 = math.copysign(1.0, (u4 / C2 + 1.0) * phidot0)  # sign of ψ̇ just after 0
    if (u4 / C2 + 1.0) * phidot0 == 0.0:
        raise InputError(f"ψ̇'(0) = (u4/C2 + 1)φ̇(0) vanishes for u4={u4!r}, phidot0={phidot0!r}: "
                         f"need u4 ≠ −C2 = {-C2!r} and phidot0 ≠ 0")

    def psidot_zero(theta, y, *args):
        return y[1] if theta > 0.0 else s0

    psidot_zero.terminal = 2
    args = (px, C1, C2)
    sol = _solve(_rhs_aug, (0.0, theta_max), _initial_state(u4, phidot0), args, rtol, atol,
                 events=psidot_zero, dense_output=True)
    zeros = sol.t_events[0]
    if zeros.size < 2:
        raise ShootingError(
            f"ψ̇ has {zeros.size} zero(s) in (0, {theta_max:g}]; need 2 "
            f"(u4={u4!r}, phidot0={phidot0!r}, px={px!r}); raise theta_max"
        )
    theta_f = float(zeros[1])
    lx = sol.sol(theta_f)[9]
    return Solution(u4=float(u4), phidot0=float(phidot0), px=float(px), C1=float(C1),
                    C2=float(C2), theta_f=theta_f, sqrt_g0=float(theta_f / abs(lx)),
                    nodes=np.array([0.0, theta_f]), _pieces=[sol.sol])


def analytic_initial_values(sqrt_g0: float, C1: float = 2.0, C2: float = 3.0):
    """(u4(0), φ̇(0), p_x, θf) of Eq. `alpha` read as a solution of Eq. `VAR4`.

    ω = 1/√(√g0 − 1), α = −(1 + ω²)/2, θf = 2π/|α|, u4 = C2(α − 1) (from
    Eq. `VAR3;b`), p_x = 0; exact when C1 = C2 (Eq. `GOOD`).

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).

    Returns
    -------
    tuple of float
        (u4(0), φ̇(0), p_x, θf): the starting guess of :func:`shoot`.

    Examples
    --------
    >>> print(analytic_initial_values(4 / 3))    # ω = √3, α = −2, θf = π
    (-9.0, 1.7320508, 0.0, 3.14159265)
    """
    if not sqrt_g0 > 1:
        raise InputError(f"sqrt_g0 must exceed 1, got {sqrt_g0!r}")
    omega = 1.0 / math.sqrt(sqrt_g0 - 1.0)
    alpha = -(1.0 + omega**2) / 2.0
    return C2 * (alpha - 1.0), omega, 0.0, 2.0 * math.pi / abs(alpha)


# --------------------------------------------------------------------------- shooting


@dataclass
class _Mesh:
    """Unknowns z = (u4, φ̇0, p_x, θh, X_1..X_{m-1}) of the half-period problem."""

    m: int

    @property
    def size(self) -> int:
        return 4 + _NSTATE * (self.m - 1)

    def starts(self, z: np.ndarray) -> list[np.ndarray]:
        X = z[4:].reshape(self.m - 1, _NSTATE)
        return [_initial_state(z[0], z[1])] + [np.concatenate([x, np.zeros(4)]) for x in X]


def _flow(y0, d, px, C1, C2, rtol, atol, stm):
    if stm:
        P0 = np.zeros((_NAUG, _NSTATE + 1))
        P0[:_NSTATE, :_NSTATE] = np.eye(_NSTATE)
        Y0 = np.concatenate([y0, P0.ravel()])
        Yf = _solve(_rhs_stm, (0.0, d), Y0, (px, C1, C2), rtol, atol).y[:, -1]
        return Yf[:_NAUG], Yf[_NAUG:].reshape(_NAUG, _NSTATE + 1)
    return _solve(_rhs_aug, (0.0, d), y0, (px, C1, C2), rtol, atol).y[:, -1], None


def _residual(z, mesh: _Mesh, sqrt_g0, C1, C2, rtol, atol, jac=True):
    """Continuity defects, then ψ̇(θh), r̂2ˣ(θh), r̂3ˣ(θh), √g0·lˣ(θh) − θh; and ∂/∂z."""
    m, n = mesh.m, _NSTATE
    px, theta_h = z[2], z[3]
    d = theta_h / m
    F = np.zeros(n * (m - 1) + 4)
    Jz = np.zeros((F.size, z.size)) if jac else None
    lx, dlx = 0.0, np.zeros(z.size)
    for k, y0 in enumerate(mesh.starts(z)):
        yf, P = _flow(y0, d, px, C1, C2, rtol, atol, jac)
        if jac:
            # d(end state)/dz: start columns, p_x, θh (through the segment length d = θh/m)
            D = np.zeros((_NAUG, z.size))
            if k == 0:
                D[:, 0], D[:, 1] = P[:, 0], P[:, 2]
            else:
                D[:, 4 + n * (k - 1):4 + n * k] = P[:, :n]
            D[:, 2] = P[:, n]
            D[:, 3] = _rhs_aug(0.0, yf, px, C1, C2) / m
        lx += yf[9]
        if jac:
            dlx += D[9]
        if k < m - 1:
            F[n * k:n * (k + 1)] = yf[:n] - z[4 + n * k:4 + n * (k + 1)]
            if jac:
                Jz[n * k:n * (k + 1)] = D[:n]
                Jz[n * k:n * (k + 1), 4 + n * k:4 + n * (k + 1)] -= np.eye(n)
        else:
            r1, r2 = yf[3:6], yf[6:9]
            r3x = r1[1] * r2[2] - r1[2] * r2[1]
            F[-4:-1] = yf[1], r2[0], r3x
            if jac:
                Jz[-4], Jz[-3] = D[1], D[6]
                Jz[-2] = (D[4] * r2[2] + r1[1] * D[8]) - (D[5] * r2[1] + r1[2] * D[7])
    F[-1] = sqrt_g0 * lx - theta_h
    if jac:
        Jz[-1] = sqrt_g0 * dlx
        Jz[-1, 3] -= 1.0
    return F, Jz


def _gauss_newton(z, mesh, sqrt_g0, C1, C2, row, value, tol, rtol, atol, max_iter=25):
    """Solve F(z) = 0 together with the linear condition row · z = value.

    Gauss–Newton on the consistent over-determined system; gives up as soon as
    the residual more than doubles (the predictor left the basin).
    """
    err_prev = math.inf
    for _ in range(max_iter):
        F, Jz = _residual(z, mesh, sqrt_g0, C1, C2, rtol, atol)
        Fa, Ja = np.append(F, row @ z - value), np.vstack([Jz, row])
        err = float(np.max(np.abs(Fa)))
        if not np.isfinite(err) or err > 2.0 * err_prev:
            raise ShootingError(f"Gauss–Newton diverged: residual {err:.3e} after {err_prev:.3e}")
        if err < tol:
            return z, err, Jz
        dz = np.linalg.lstsq(Ja, -Fa, rcond=None)[0]
        step = float(np.max(np.abs(dz[:4])))
        if step > 2.0:  # damp wild steps on the (u4, φ̇0, p_x, θh) block
            dz *= 2.0 / step
        z, err_prev = z + dz, err
    raise ShootingError(f"Gauss–Newton did not converge: residual {err:.3e} > tol {tol:.1e}")


def _mesh_for(theta_h: float, segment_length: float) -> _Mesh:
    if not segment_length > 0:
        raise InputError(f"segment_length must be positive, got {segment_length!r}")
    return _Mesh(max(1, math.ceil(theta_h / segment_length - 1e-9)))


def _z_from_solution(sol: Solution, mesh: _Mesh, theta_h: float | None = None) -> np.ndarray:
    """Unknowns for ``mesh`` read off ``sol`` at the same fractions of its half period."""
    th_old = 0.5 * sol.theta_f
    s_k = np.arange(1, mesh.m) / mesh.m
    X = sol.state(s_k * th_old)[:, :_NSTATE] if mesh.m > 1 else np.zeros((0, _NSTATE))
    th = th_old if theta_h is None else theta_h
    return np.concatenate([[sol.u4, sol.phidot0, sol.px, th], X.ravel()])


def _z_from_values(u4, phidot0, px, theta_h, mesh, C1, C2, rtol, atol):
    z = np.array([u4, phidot0, px, theta_h])
    if mesh.m == 1:
        return z
    sol = _solve(_rhs_aug, (0.0, theta_h), _initial_state(u4, phidot0), (px, C1, C2),
                 rtol, atol, dense_output=True)
    X = sol.sol(np.arange(1, mesh.m) / mesh.m * theta_h)[:_NSTATE].T
    return np.concatenate([z, X.ravel()])


class _Reflected:
    """Dense output on [θh, θf] as the mirror image 𝓡 of the first half (Sec. X symmetry)."""

    def __init__(self, first_half, theta_h: float):
        self.first_half, self.theta_h = first_half, theta_h
        self.y_h = first_half(np.array([theta_h]))[0]

    def __call__(self, theta_m: np.ndarray) -> np.ndarray:
        y = self.first_half(2.0 * self.theta_h - np.asarray(theta_m)).T  # (13, m)
        out = np.empty_like(y)
        out[:_NSTATE] = _reflect(y[:_NSTATE])
        out[9:12] = self.y_h[9:12, None] + _S[:, None] * (self.y_h[9:12, None] - y[9:12])
        out[12] = 2.0 * self.y_h[12] - y[12]
        return out


def _build(z, mesh, C1, C2, rtol, atol, err) -> Solution:
    """Solution from the half-period unknowns.

    Dense output: the m segments on [0, θh] and their mirror image on [θh, θf].
    Diagnostics: the period is also integrated forward, segment by segment, the
    segments on [θh, θf] starting from 𝓡 X_k (and the first from the flow at θh);
    ``periodicity_residuals`` and ``continuity_defect`` are those of that forward run.
    """
    m = mesh.m
    theta_h = float(z[3])
    d = theta_h / m
    starts = mesh.starts(z)
    pieces, acc, y_end, defect = [], np.zeros(4), None, 0.0
    for j in range(2 * m):
        y0 = starts[j].copy() if j < m else (y_end.copy() if j == m else
                                             _reflect(starts[2 * m - j]))
        if j > 0:
            defect = max(defect, float(np.max(np.abs(y0[:_NSTATE] - y_end[:_NSTATE]))))
        y0[9:] = acc
        sol = _solve(_rhs_aug, (j * d, (j + 1) * d), y0, (z[2], C1, C2), rtol, atol,
                     dense_output=j < m)
        if j < m:
            pieces.append(sol.sol)
        y_end = sol.y[:, -1]
        acc = y_end[9:].copy()
    nodes = np.append(np.arange(m + 1) * d, 2.0 * theta_h)
    nodes[m] = theta_h

    def first_half(theta_m):
        k_m = np.clip(np.searchsorted(nodes[:m + 1], theta_m, side="right") - 1, 0, m - 1)
        out = np.empty((np.size(theta_m), _NAUG))
        for k in np.unique(k_m):
            out[k_m == k] = pieces[k](theta_m[k_m == k]).T
        return out

    mirror = _Reflected(first_half, theta_h)
    theta_f = 2.0 * theta_h
    lx = 2.0 * mirror.y_h[9]
    return Solution(u4=float(z[0]), phidot0=float(z[1]), px=float(z[2]), C1=float(C1),
                    C2=float(C2), theta_f=theta_f, sqrt_g0=float(theta_f / abs(lx)),
                    nodes=nodes, _pieces=pieces + [mirror], shooting_residual=float(err),
                    segments=m, _forward_end=y_end, continuity_defect=defect)


def _validate(sol: Solution, sqrt_g0: float, check_tol: float) -> None:
    """Reject solutions whose forward integration does not close (single-shooting blow-up)."""
    bad = max(sol.max_periodicity_residual, sol.continuity_defect, abs(sol.sqrt_g0 - sqrt_g0))
    if not bad < check_tol:
        raise ShootingError(
            f"theta_f={sol.theta_f:.6g}: forward integration misses the periodic orbit by "
            f"{bad:.2e} > check_tol={check_tol:.1e}; use a shorter segment_length"
        )


def shoot(
    sqrt_g0: float,
    theta_f: float,
    C1: float = 2.0,
    C2: float = 3.0,
    guess: tuple[float, float, float] | Solution | None = None,
    tol: float = 1e-10,
    segment_length: float = math.inf,
    check_tol: float = 1e-6,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Solution:
    r"""Periodic solution of Eq. `VAR4` with period θf and L/λ = √g0, by shooting.

    Finds the initial values u4(0), φ̇(0) and the multiplier p = (p_x, 0, 0)
    of the solution that starts from ψ̇ = 0, r̂1 = x̂, r̂2 = ŷ and, after the
    angle θf, returns to that frame with its centre line advanced by
    λ = L/√g0 along x̂ (L = Rθf the material length, λ the period).

    Parameters
    ----------
    sqrt_g0 : float
        √g0 = L/λ, the material length of the centre line over its period;
        must exceed 1. The paper's strip (Fig. `strip_comparison`) has 4/3.
    theta_f : float
        The period θf in angle, > 0; the paper's strip has θf = π.
    C1, C2 : float, optional
        Bending and torsion coefficients of Eq. `MIN1`, > 0. The two-layer
        lattice gives 2 and 3 (Eq. `dominant`); for C1 = C2 the analytic
        solution of Eq. `vectors` is exact (Eq. `GOOD`).
    guess : (float, float, float) or Solution, optional
        Where the iteration starts: (u4(0), φ̇(0), p_x), or a nearby Solution
        (the previous one along a branch), whose states are re-sampled at the
        segment starts. Default: :func:`analytic_initial_values`, the
        analytic solution of Eq. `alpha` read as initial values.
    tol : float, optional
        Gauss–Newton stops when the largest residual is below ``tol``.
    segment_length : float, optional
        Longest stretch of θ integrated in one piece: [0, θf/2] is split into
        ceil(θf/(2·segment_length)) segments (multiple shooting), whose start
        states become unknowns. ``math.inf`` (the default) is single shooting;
        errors grow exponentially along the orbit, so long periods need
        about π/2.
    check_tol : float, optional
        Largest accepted miss of the forward check: the whole period is
        integrated segment by segment, and its periodicity residuals, the
        defects between segments and |√g0 − ``sqrt_g0``| must stay below it.
    rtol, atol : float, optional
        Tolerances of the DOP853 integrator.

    Returns
    -------
    Solution
        One period θ ∈ [0, θf] with dense output: the first half as integrated,
        the second half its mirror image 𝓡. ``shooting_residual``,
        ``segments``, :meth:`Solution.periodicity_residuals` and ``H_drift``
        describe the convergence; :meth:`Solution.energy` is Eq. `dominant`
        in 𝒦a³ for the paper's strip.

    Raises
    ------
    InputError
        If ``sqrt_g0`` ≤ 1, ``theta_f`` ≤ 0, ``C1`` or ``C2`` ≤ 0, or
        ``segment_length`` ≤ 0 (the message names the value).
    ShootingError
        If Gauss–Newton diverges or does not converge in 25 iterations, an
        integration fails, or the converged orbit misses itself by more than
        ``check_tol`` when integrated forward (then try a shorter
        ``segment_length`` or a closer ``guess``).

    Notes
    -----
    Eq. `VAR4` (rows `VAR3;a`–`VAR3;e` of the paper) for p = (p_x, 0, 0):

    .. math::

        u_4' &= \vec p\cdot\hat r_2 + (C_1 - C_2)\,\dot\phi\dot\psi, \qquad
        \dot\psi' = u_4\dot\phi/C_2 + \dot\phi, \\
        \dot\phi' &= \big[\vec p\cdot(\hat r_1\times\hat r_2) - u_4\dot\psi\big]/C_1
                     - \dot\psi, \\
        \hat r_1' &= \dot\phi\,\hat r_1\times\hat r_2 + \hat r_2, \qquad
        \hat r_2' = \dot\psi\,\hat r_1\times\hat r_2 - \hat r_1.

    With p ∥ x̂ the equations are reversible (module docstring), and the start
    lies on the fixed set of the reversal, so a solution that meets that set
    again at the half period θh = θf/2 is periodic. The residuals solved for,
    with unknowns (u4(0), φ̇(0), p_x, θh) and the segment start states, are

    .. math::

        \dot\psi(\theta_h) = 0, \quad \hat r_2^x(\theta_h) = 0, \quad
        \hat r_3^x(\theta_h) = 0, \quad
        \sqrt{g_0}\int_0^{\theta_h}\hat r_1^x\,d\theta = \theta_h, \quad
        \theta_h = \theta_f/2,

    and continuity at the segment joins. The Noether charge of rotations
    about x̂ vanishes on these solutions, so only three of the first four are
    independent; the consistent over-determined system is solved by
    Gauss–Newton (least squares), steps in (u4(0), φ̇(0), p_x, θh) capped at 2.
    ψ̇ vanishes at 0, θf/2 and θf: θf is its second zero
    (docs/paper_notes.md, "The shooting numbers").

    Examples
    --------
    >>> sol = shoot(4 / 3, math.pi)              # Fig. `strip_comparison`
    >>> round(sol.u4, 5), round(sol.phidot0, 5), round(sol.px, 5)
    (-9.26051, 1.81301, -4.45956)
    >>> round(sol.energy(), 4)                   # the paper's 1.3557
    1.3557
    """
    _check_C(C1, C2)
    if not sqrt_g0 > 1:
        raise InputError(f"sqrt_g0 must exceed 1, got {sqrt_g0!r}")
    if not theta_f > 0:
        raise InputError(f"theta_f must be positive, got {theta_f!r}")
    theta_h = 0.5 * theta_f
    mesh = _mesh_for(theta_h, segment_length)
    if isinstance(guess, Solution):
        z = _z_from_solution(guess, mesh, theta_h)
    else:
        u4, ph, px = analytic_initial_values(sqrt_g0, C1, C2)[:3] if guess is None else guess
        z = _z_from_values(u4, ph, px, theta_h, mesh, C1, C2, rtol, atol)
    e3 = np.zeros(z.size)
    e3[3] = 1.0
    z, err, _ = _gauss_newton(z, mesh, sqrt_g0, C1, C2, e3, theta_h, tol, rtol, atol)
    sol = _build(z, mesh, C1, C2, rtol, atol, err)
    _validate(sol, sqrt_g0, check_tol)
    return sol


# --------------------------------------------------------------------------- continuation


def _rotate_x(y_m9: np.ndarray, beta_m: np.ndarray) -> np.ndarray:
    """Rotate r̂1, r̂2 of states (m, ≥9) about x̂ by angles β_m (a symmetry when p ∥ x̂)."""
    out = np.array(y_m9, dtype=float, copy=True)
    c, s = np.cos(beta_m), np.sin(beta_m)
    for i in (3, 6):
        vy, vz = y_m9[:, i + 1], y_m9[:, i + 2]
        out[:, i + 1], out[:, i + 2] = c * vy - s * vz, s * vy + c * vz
    return out


def _inserted(sol: Solution, theta_h: float, mesh: _Mesh) -> np.ndarray:
    """Unknowns for half period ``theta_h`` > θf/2: a piece of the solution's own middle
    (helical on long branches) is inserted at θf/4, the later part turned about x̂ by the
    frame's rotation rate there, so the end condition r̂1(θh) ∥ x̂ still holds."""
    mid = 0.25 * sol.theta_f
    delta = theta_h - 2.0 * mid
    y_mid = sol.state([mid])[0]
    f = _rhs_aug(mid, y_mid, sol.px, sol.C1, sol.C2)
    r = y_mid[3:9].reshape(2, 3)
    dr = f[3:9].reshape(2, 3)
    r3, dr3 = np.cross(r[0], r[1]), np.cross(dr[0], r[1]) + np.cross(r[0], dr[1])
    rate = 0.5 * (np.cross(r[0], dr[0]) + np.cross(r[1], dr[1]) + np.cross(r3, dr3))[0]
    theta_k = np.arange(1, mesh.m) / mesh.m * theta_h
    src_k = np.where(theta_k <= mid, theta_k, np.maximum(theta_k - delta, mid))
    beta_k = rate * np.clip(theta_k - mid, 0.0, delta)
    X = _rotate_x(sol.state(src_k), beta_k)[:, :_NSTATE] if mesh.m > 1 else np.zeros((0, 9))
    return np.concatenate([[sol.u4, sol.phidot0, sol.px, theta_h], X.ravel()])



def _tangent(Jz: np.ndarray, prev4: np.ndarray | None) -> np.ndarray:
    """Null vector of the (rank-deficient by one) Jacobian, scaled to |t[:4]| = 1."""
    t = np.linalg.svd(Jz)[2][-1]
    t /= np.linalg.norm(t[:4])
    if prev4 is None:
        return t if t[3] > 0 else -t
    return t if t[:4] @ prev4 >= 0 else -t


def iter_continuation(
    sqrt_g0: float,
    theta_f_stop: float,
    C1: float = 2.0,
    C2: float = 3.0,
    start: Solution | None = None,
    method: str = "arclength",
    ds: float = 0.05,
    ds_min: float = 1e-4,
    ds_max: float = 2.0,
    segment_length: float = math.pi / 2,
    tol: float = 1e-10,
    check_tol: float = 1e-6,
    max_steps: int = 10_000,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Iterator[Solution]:
    """Yield solutions along the branch at fixed √g0, θf increasing, until θf ≥ ``theta_f_stop``.

    ``method="arclength"``: pseudo-arclength in (u4, φ̇0, p_x, θh) with a tangent
    predictor (passes folds in θf).  ``method="natural"``: steps of ``ds`` in
    θh = θf/2 with a secant predictor.  ``method="insert"``: steps of ``ds`` in
    θh, predicted by inserting a stretch of the solution's middle (helical on
    long branches, see :func:`_inserted`): large steps, no folds.
    ``segment_length`` sets multiple shooting (math.inf = single shooting).
    A step fails when Gauss–Newton does not converge or the forward check
    exceeds ``check_tol``; steps halve on failure and the generator stops
    quietly when ds < ``ds_min``.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1, fixed along the branch.
    theta_f_stop : float
        Stop once θf reaches it.
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).
    start : Solution, optional
        The first solution; default :func:`shoot` at one analytic period.
    method : {"arclength", "natural", "insert"}
        The predictor, as above.
    ds, ds_min, ds_max : float
        The first, smallest and largest step.
    segment_length : float
        The θ length of a shooting segment (math.inf: single shooting).
    tol, check_tol : float
        Gauss–Newton's tolerance and the forward check's.
    max_steps : int
        At most this many steps.
    rtol, atol : float
        The integrator's tolerances.

    Yields
    ------
    Solution
        Each new point of the branch, θf increasing.

    Raises
    ------
    InputError
        For an unknown method or bad values.
    """
    if method not in ("arclength", "natural", "insert"):
        raise InputError(f"method must be 'arclength', 'natural' or 'insert', got {method!r}")
    if start is None:
        start = shoot(sqrt_g0, analytic_initial_values(sqrt_g0, C1, C2)[3], C1, C2, tol=tol,
                      segment_length=segment_length, check_tol=check_tol, rtol=rtol, atol=atol)
    sol, prev = start, None
    yield sol
    mesh = _mesh_for(0.5 * sol.theta_f, segment_length)
    z = _z_from_solution(sol, mesh)
    _, Jz = _residual(z, mesh, sqrt_g0, C1, C2, rtol, atol)
    t = _tangent(Jz, None)
    for _ in range(max_steps):
        if sol.theta_f >= theta_f_stop:
            return
        try:
            row, trial = np.zeros(z.size), mesh
            if method == "arclength":  # tangent predictor, corrector ⟂ tangent in 4-space
                zp = z + ds * t
                row[:4] = t[:4]
            elif method == "natural":  # secant predictor, θh fixed
                zp = z.copy() if prev is None else z + (z - prev) * ds / (z[3] - prev[3])
                zp[3] = z[3] + ds
                row[3] = 1.0
            else:  # insert helix in the middle, θh fixed
                trial = _mesh_for(z[3] + ds, segment_length)
                zp = _inserted(sol, z[3] + ds, trial)
                row = np.zeros(zp.size)
                row[3] = 1.0
            z_new, err, Jz = _gauss_newton(zp, trial, sqrt_g0, C1, C2, row, row @ zp, tol,
                                           rtol, atol, max_iter=8)
            new = _build(z_new, trial, C1, C2, rtol, atol, err)
            _validate(new, sqrt_g0, check_tol)
        except (ShootingError, np.linalg.LinAlgError, ValueError):
            ds *= 0.5
            if ds < ds_min:
                return
            continue
        prev, z, sol, mesh = z, z_new, new, trial
        yield sol
        if method == "arclength":
            t = _tangent(Jz, t[:4])
        ds = min(ds * 1.5, ds_max)
        m_new = _mesh_for(z[3], segment_length)
        if m_new.m != mesh.m and method != "insert":  # re-mesh from the dense output
            mesh, prev = m_new, None
            z = _z_from_solution(sol, mesh)
            _, Jz = _residual(z, mesh, sqrt_g0, C1, C2, rtol, atol)
            t = _tangent(Jz, t[:4])


def continuation(
    sqrt_g0: float,
    theta_f_stop: float,
    C1: float = 2.0,
    C2: float = 3.0,
    callback: Callable[[Solution], None] | None = None,
    **kwargs,
) -> list[Solution]:
    """List of :func:`iter_continuation`; ``callback(sol)`` is called on each new solution.

    Parameters
    ----------
    sqrt_g0, theta_f_stop, C1, C2
        As for :func:`iter_continuation`.
    callback : callable, optional
        Called with each new Solution.
    **kwargs
        The other options of :func:`iter_continuation`.

    Returns
    -------
    list of Solution
        The branch, θf increasing.
    """
    out = []
    for sol in iter_continuation(sqrt_g0, theta_f_stop, C1, C2, **kwargs):
        out.append(sol)
        if callback is not None:
            callback(sol)
    return out


def solve_period(sqrt_g0: float, theta_f: float, C1: float = 2.0, C2: float = 3.0) -> Solution:
    """The periodic solution of period ``theta_f`` on the branch at ``sqrt_g0``.

    Up to one analytic period Θ = 2π/|α| (Eq. `vectors`), shooting from the
    analytic guess; beyond it, pseudo-arclength continuation along the branch
    at fixed √g0 to θf, then multiple shooting (segments of π/2) from the
    nearest solution: one long wave over a strip of many analytic periods.
    The continuation takes seconds for θf = 2Θ and minutes for θf = 6Θ.

    Parameters
    ----------
    sqrt_g0 : float
        √g0 > 1.
    theta_f : float
        The period θf.
    C1, C2 : float
        The bending and twisting stiffnesses (2 and 3 for the paper's lattice).

    Returns
    -------
    Solution
        The periodic solution.

    Raises
    ------
    ShootingError
        When shooting does not converge.
    """
    from .analytic import theta_period

    theta_1 = theta_period(sqrt_g0)
    if theta_f <= theta_1 * (1 + 1e-12):
        return shoot(sqrt_g0=sqrt_g0, theta_f=theta_f, C1=C1, C2=C2)
    branch = continuation(sqrt_g0, theta_f, C1, C2, method="arclength")
    nearest = min(branch, key=lambda sol: abs(sol.theta_f - theta_f))
    return shoot(sqrt_g0=sqrt_g0, theta_f=theta_f, C1=C1, C2=C2, guess=nearest,
                 segment_length=math.pi / 2)  # multiple shooting: long periods
