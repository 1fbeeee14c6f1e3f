"""LeafLBFGS: L-BFGS in compact form on a preallocated float32 history, in Numba.

relax()'s default optimizer; the class docstring says how a step goes. The
history passes and the combination of its rows are Numba kernels over blocks
of :data:`_BLOCK` elements.
"""

from __future__ import annotations

import numpy as np
from ase.optimize.optimize import Optimizer
from numba import njit

from ..kernels.arrays import max_norm2
from .base import OneCallOptimizer

__all__ = ["LeafLBFGS", "compact_weights"]


#: elements per block of the history passes (a multiple of 3: whole atoms; ~12 kB of float64)
_BLOCK = 3 * 512


@njit(cache=True, fastmath=True)
def _history_dots(g_n, s_mn, y_mn, slots_k, h, sg_k, yg_k, syh_k, yyh_k):  # pragma: no cover
    """s_j·g, y_j·g, s_j·y_h and y_j·y_h for the slots j in use: each history row read once.

    Blocked so that the block of g and of the newest row y_h stays in L1
    while the rows stream past; the dot products are accumulated in float64
    whatever the history's dtype. (Blocks are counted, not stepped over:
    with ``range(0, n, step)`` outside, LLVM left the inner loops scalar, 10× slower.)
    """
    n, k = len(g_n), len(slots_k)
    for c in range(k):
        sg_k[c] = yg_k[c] = syh_k[c] = yyh_k[c] = 0.0
    for block in range((n + _BLOCK - 1) // _BLOCK):
        b0 = block * _BLOCK
        size = min(_BLOCK, n - b0)
        for c in range(k):
            j = slots_k[c]
            a1 = a2 = a3 = a4 = 0.0
            for u in range(size):
                t = b0 + u
                sv = np.float64(s_mn[j, t])
                yv = np.float64(y_mn[j, t])
                gv = g_n[t]
                yh = np.float64(y_mn[h, t])
                a1 += sv * gv
                a2 += yv * gv
                a3 += sv * yh
                a4 += yv * yh
            sg_k[c] += a1
            yg_k[c] += a2
            syh_k[c] += a3
            yyh_k[c] += a4


@njit(cache=True, fastmath=True)
def _combine(g_n, s_mn, y_mn, slots_k, ws_k, wy_k, gamma, x0_n, d_n, x_n):  # pragma: no cover
    """d = −γ g + Σ_j (ws_j s_j + wy_j y_j), and the full trial x = x₀ + d, in one pass.

    Returns (d·g, max over atoms of |d_atom|²) for the line search.
    """
    n, k = len(g_n), len(slots_k)
    buf = np.empty(_BLOCK)
    dg = 0.0
    big = 0.0
    for block in range((n + _BLOCK - 1) // _BLOCK):
        b0 = block * _BLOCK
        size = min(_BLOCK, n - b0)
        for u in range(size):
            buf[u] = -gamma * g_n[b0 + u]
        for c in range(0, k - 1, 2):        # two pairs a sweep: half the traffic on buf
            i, j = slots_k[c], slots_k[c + 1]
            wsi, wyi, wsj, wyj = ws_k[c], wy_k[c], ws_k[c + 1], wy_k[c + 1]
            for u in range(size):
                t = b0 + u
                buf[u] += (wsi * np.float64(s_mn[i, t]) + wyi * np.float64(y_mn[i, t])
                           + wsj * np.float64(s_mn[j, t]) + wyj * np.float64(y_mn[j, t]))
        if k % 2:
            j = slots_k[k - 1]
            ws, wy = ws_k[k - 1], wy_k[k - 1]
            for u in range(size):
                buf[u] += ws * np.float64(s_mn[j, b0 + u]) + wy * np.float64(y_mn[j, b0 + u])
        for u in range(size):
            t = b0 + u
            r = buf[u]
            d_n[t] = r
            x_n[t] = x0_n[t] + r
            dg += r * g_n[t]
        for u in range(0, size - 2, 3):  # whole atoms: _BLOCK is a multiple of 3
            r2 = buf[u] * buf[u] + buf[u + 1] * buf[u + 1] + buf[u + 2] * buf[u + 2]
            big = r2 if r2 > big else big
    return dg, big


@njit(cache=True)
def _push_pair(x_n, x0_n, g_n, g0_n, s_n, y_n):  # pragma: no cover
    """s = x − x₀, y = g − g₀ into a history row; then x₀ = x, g₀ = g. Returns (s·y, y·y)."""
    sy = yy = 0.0
    for t in range(len(x_n)):
        s = x_n[t] - x0_n[t]
        y = g_n[t] - g0_n[t]
        s_n[t] = s
        y_n[t] = y
        sy += s * y
        yy += y * y
        x0_n[t] = x_n[t]
        g0_n[t] = g_n[t]
    return sy, yy


@njit(cache=True)
def _trial(x0_n, d_n, stp, x_n):  # pragma: no cover
    """x = x0 + stp·d."""
    for t in range(len(x_n)):
        x_n[t] = x0_n[t] + stp * d_n[t]


def compact_weights(sy_kk, yy_kk, sg_k, yg_k) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(ws, wy, γ) with −H g = −γ g + S ws + Y wy: L-BFGS in compact form.

    Byrd, Nocedal & Schnabel (Math. Prog. 63, 129, 1994), Eq. (2.6) with
    H₀ = γ I, γ = s·y / y·y of the newest pair: for columns ordered oldest to
    newest, R = triu(SᵀY), D = diag(R),
    H = γ I + [S γY] [[R⁻ᵀ(D + γ YᵀY)R⁻¹, −R⁻ᵀ], [−R⁻¹, 0]] [Sᵀ; γ Yᵀ].
    The same H as the two-loop recursion, from 2m dot products and one
    combination of the rows instead of 4m passes over them.

    Parameters
    ----------
    sy_kk : numpy.ndarray
        Shape (k, k): SᵀY, entry (i, j) = s_i·y_j, of the k stored pairs, oldest to newest.
    yy_kk : numpy.ndarray
        Shape (k, k): YᵀY.
    sg_k : numpy.ndarray
        Shape (k,): Sᵀg, s_i·g with the gradient g.
    yg_k : numpy.ndarray
        Shape (k,): Yᵀg.

    Returns
    -------
    tuple of (numpy.ndarray, numpy.ndarray, float) or None
        ``(ws, wy, γ)``, ws and wy of shape (k,); None when a diagonal s_i·y_i or the
        newest y·y is not positive (curvature lost to rounding: the caller restarts).

    Examples
    --------
    One pair, s = (1, 0), y = (2, 0), at g = y: −H g = −s, the secant condition.

    >>> import numpy as np
    >>> from aseleaf.optimize.lbfgs import compact_weights
    >>> compact_weights(np.array([[2.0]]), np.array([[4.0]]), np.array([2.0]), np.array([4.0]))
    (array([-1.]), array([0.5]), 0.5)
    """
    from scipy.linalg import solve_triangular

    r_kk = np.triu(sy_kk)
    d_k = np.diag(r_kk)
    if not np.all(d_k > 0) or not yy_kk[-1, -1] > 0:
        return None  # curvature lost to rounding of the stored rows: the caller restarts
    gamma = float(d_k[-1] / yy_kk[-1, -1])
    u_k = solve_triangular(r_kk, sg_k, check_finite=False)
    top_k = solve_triangular(r_kk, d_k * u_k + gamma * (yy_kk @ u_k) - gamma * yg_k,
                             trans="T", check_finite=False)
    return -top_k, gamma * u_k, gamma


class LeafLBFGS(OneCallOptimizer):
    """L-BFGS in compact form on a preallocated float32 history, with a backtracking line search.

    Each ASE step is one energy and force call at a trial point
    x = x₀ + α d, d = −H g₀ the L-BFGS direction from the last accepted
    point x₀. A trial is accepted when the energy went down enough (Armijo,
    E ≤ E₀ + c₁ α d·g₀, allowing rounding of a few ulps of E₀); then the pair
    (s, y) = (x − x₀, g − g₀) enters the history (if s·y > 0) and a new
    direction is taken with α = 1, cut so no atom moves more than
    ``maxstep``. Otherwise α shrinks by cubic interpolation (to 0.1–0.5 of
    itself); after ``maxls`` shrinks in a row the history is dropped and the
    search restarts along −g₀/``alpha``. The energy of accepted points never
    rises (beyond rounding).

    The direction is the compact representation of Byrd, Nocedal & Schnabel
    (:func:`compact_weights`): one pass over the history for the 2m dot
    products with g (and with the newest y, which keeps the small matrices
    SᵀY and YᵀY up to date), one pass to combine the rows. The history is two
    preallocated (m, 3N) rings stored as float32 by default: each step then
    reads 2 × 2m × 3N × 4 bytes, a quarter of the two-loop recursion's
    float64 traffic, and at the Fig. `Membrane_setup` size (m = 10, 17 MB)
    it stays in this machine's L3 cache. The dot products and everything else
    are float64; rounding the rows changes the quasi-Newton model by one part
    in 10⁷, not the line search, which decides with float64 E and g. All
    state is NumPy arrays and numbers, so :mod:`aseleaf.checkpoint` saves it
    exactly.

    Parameters
    ----------
    atoms : Atoms or a filter (e.g. ``FrechetCellFilter``)
    memory : int
        m, the correction pairs kept.
    maxstep : float
        Largest distance any atom moves in one trial (units of a).
    alpha : float
        1/H₀ for the first step and after a restart (ASE's LBFGS default 70).
    c1 : float
        Armijo constant.
    maxls : int
        Shrinks of α in a row before the history is dropped.
    history : str
        dtype of the stored pairs, ``"float32"`` or ``"float64"``.
    restart, logfile, trajectory, **kwargs
        As for :class:`ase.optimize.optimize.Optimizer` (no restart files:
        :func:`aseleaf.relax` checkpoints instead).
    """

    defaults = {**Optimizer.defaults, "memory": 10, "alpha": 70.0, "c1": 1e-4, "maxls": 20,
                "history": "float32"}

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None,
                 memory: int | None = None, maxstep: float | None = None,
                 alpha: float | None = None, c1: float | None = None, maxls: int | None = None,
                 history: str | None = None, **kwargs):
        d = self.defaults
        self.memory = int(d["memory"] if memory is None else memory)
        self.maxstep = float(d["maxstep"] if maxstep is None else maxstep)
        self.alpha = float(d["alpha"] if alpha is None else alpha)
        self.c1 = float(d["c1"] if c1 is None else c1)
        self.maxls = int(d["maxls"] if maxls is None else maxls)
        self.history = str(d["history"] if history is None else history)
        if self.memory < 1 or self.maxls < 1 or not (self.maxstep > 0 and self.alpha > 0):
            raise ValueError("memory, maxls, maxstep and alpha must be positive")
        if self.history not in ("float32", "float64"):
            raise ValueError(f"history must be 'float32' or 'float64', not {self.history!r}")
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)

    def initialize(self) -> None:
        n, m = self.optimizable.ndofs(), self.memory
        self.s = np.zeros((m, n), dtype=self.history)
        self.y = np.zeros((m, n), dtype=self.history)
        self.sy = np.zeros((m, m))      # sy[i, j] = s_i·y_j, set when pair j arrives
        self.yy = np.zeros((m, m))      # yy[i, j] = y_i·y_j
        self._dots = np.zeros((4, m))   # scratch: s·g, y·g, s·y_new, y·y_new per pair
        self.x0, self.g0, self.d, self.x = (np.zeros(n) for _ in range(4))
        self.k = self.head = 0          # pairs held; ring slot of the next pair
        self.f0 = self.dg0 = self.stp = 0.0
        self.searching = False          # a trial point is out and waiting for its energy
        self.nls = 0                    # shrinks of α in this line search
        self.restarts = 0

    def read(self):
        raise NotImplementedError("LeafLBFGS keeps no restart file; use aseleaf.relax(checkpoint=)")

    def step(self, f=None) -> None:
        """One energy and force call's worth: judge the trial point, send out the next.

        Parameters
        ----------
        f : array (N, 3) or (3N,), optional
            The forces at the current point, as ASE's ``step(f)`` takes them;
            None: the optimizable's (what ASE's step loop passes).
        """
        g = np.ascontiguousarray(self.gradient(f), dtype=np.float64)
        e = float(self.optimizable.get_value())
        if not self.searching:                       # the first step: x0 is here
            self.x0[:] = self.optimizable.get_x()
            self._accept(e, g, pair=False)
        elif self._acceptable(e):
            self._accept(e, g, pair=True)
        else:
            self._shrink(e, g)
        self.optimizable.set_x(self.x)

    def _acceptable(self, f: float) -> bool:
        """Armijo's test of the trial's energy f, allowing a few ulps of rounding of E₀."""
        tol = 4 * np.finfo(float).eps * abs(self.f0)
        return f <= self.f0 + self.c1 * self.stp * self.dg0 + tol

    def _accept(self, f: float, g: np.ndarray, pair: bool) -> None:
        """Make the trial point x₀ and send out the first trial along a new direction."""
        new = -1
        if pair:
            i = self.head
            sy, yy = _push_pair(self.x, self.x0, g, self.g0, self.s[i], self.y[i])
            if sy > 0 and yy > 0:
                new, self.head, self.k = i, (i + 1) % self.memory, min(self.k + 1, self.memory)
            else:  # not kept; its slot held the oldest pair if the ring was full
                self.k = min(self.k, self.memory - 1)
        else:
            self.g0[:] = g
        self.f0 = f
        self._direction(new)

    def _direction(self, new: int = -1) -> None:
        """d = −H g₀ (or the restart's −g₀/alpha) and the first trial along it."""
        m, k = self.memory, self.k
        full = False
        if k:
            slots = (self.head - k + np.arange(k)) % m           # oldest to newest
            dots = self._dots[:, :k]
            _history_dots(self.g0, self.s, self.y, slots, slots[-1], *dots)
            if new >= 0:                                        # the newest pair's column
                self.sy[slots, new] = dots[2]
                self.yy[slots, new] = self.yy[new, slots] = dots[3]
            grid = np.ix_(slots, slots)
            w = compact_weights(self.sy[grid], self.yy[grid], dots[0], dots[1])
            if w is not None:
                self.dg0, big = _combine(self.g0, self.s, self.y, slots, *w, self.x0,
                                         self.d, self.x)
                full = True
        if not full or not self.dg0 < 0:            # no history, or not downhill: restart
            self.k, full = 0, False
            np.multiply(self.g0, -1.0 / self.alpha, out=self.d)
            self.dg0 = float(np.dot(self.d, self.g0))
            big = max_norm2(self.d)
        longest = float(np.sqrt(big))
        self.stp = min(1.0, self.maxstep / longest) if longest > 0 else 1.0
        if not (full and self.stp == 1.0):          # _combine wrote x = x0 + d already
            _trial(self.x0, self.d, self.stp, self.x)
        self.searching, self.nls = True, 0

    def _shrink(self, f: float, g: np.ndarray) -> None:
        """The trial raised the energy too much: a shorter one along d, or a restart."""
        self.nls += 1
        if self.nls > self.maxls:
            self.restarts += 1
            self.k = 0
            self._direction()
            return
        a, f0, df0 = self.stp, self.f0, self.dg0
        dfa = float(np.dot(g, self.d))
        # the cubic through (0, f0, df0) and (a, f, dfa); its minimiser, kept in [0.1a, 0.5a]
        d1 = df0 + dfa - 3 * (f0 - f) / a
        disc = d1 * d1 - df0 * dfa
        new = 0.5 * a
        if disc >= 0 and np.isfinite(disc):
            d2 = np.sqrt(disc)
            den = dfa - df0 + 2 * d2
            if den != 0:
                new = a - a * (dfa + d2 - d1) / den
        if not np.isfinite(new):
            new = 0.5 * a
        self.stp = min(max(new, 0.1 * a), 0.5 * a)
        _trial(self.x0, self.d, self.stp, self.x)
