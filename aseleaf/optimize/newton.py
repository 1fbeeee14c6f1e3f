"""LeafNewton: LeafLBFGS far from a minimum, Newton on the exact Hessian near it.

Measured on the quick Fig. `Membrane_setup` sheet (4,800 atoms): from the
waves start LeafLBFGS reaches fmax 1e-3 in 4,148 steps and 1e-4 in 15,139;
Newton steps on the exact Hessian (:mod:`aseleaf.hessian`), shifted to be
positive definite, crawl while the state is still far from a minimum (300
steps from the fmax 1e-3 state gained 0.3 𝒦a³ and left fmax at 5e-2, the
Hessian indefinite), and converge quadratically once it is near one (7
steps from the 1e-4 state to fmax 2e-11). So the cheap L-BFGS steps do the
descent and Newton the finish; what decides when to switch is whether the
Hessian is positive definite, tried (one factorisation) whenever fmax is
below ``newton_fmax`` and the last try is ``retry`` steps back (twice as many
after each failed try, up to 16 times: a try costs a factorisation).

Each ASE step is one energy and force call, as in LeafLBFGS. In the Newton
phase a direction is d = −(H + μI)⁻¹g at the last accepted point, μ = shift
(in units of 2𝒦/a, the stiffness scale of a bond) raised tenfold until the
factor is positive definite, and lowered tenfold after each full step; the
trial is x₀ + αd with LeafLBFGS's Armijo test and cubic backtracking. After
``maxls`` shrinks μ is raised and a new direction taken; beyond ``max_shift``
(the Hessian has negative curvature that large, so the state is not near a
minimum) the run returns to L-BFGS. After the first Newton step the system
is solved by conjugate gradients preconditioned by the kept factor, and
factored anew only when that does not converge in ``cg_maxiter`` iterations.
``trust=True`` makes the Newton phase a trust region (Steihaug–Toint CG on
the exact Hessian in the kept factor's norm), which follows negative curvature.
``descent="projected"`` replaces the L-BFGS steps by steps on factors of the
clamped Hessian H⁺ (slower; on Fig. `Membrane_setup` they end in lower minima:
docs/second_order.md). A checkpoint saves the points (and gradients) the
kept factors were made at, not the factors: a resumed run rebuilds them there
and follows the uninterrupted one step for step.
"""

from __future__ import annotations

import numpy as np

from ..kernels.arrays import max_norm2
from .lbfgs import LeafLBFGS, _trial

__all__ = ["LeafNewton", "DESCENTS"]

#: how LeafNewton descends before its Newton phase: LeafLBFGS's steps, or steps preconditioned
#: by a factor of the projected Hessian (slower, and on Fig. Membrane_setup into lower minima)
DESCENTS = ("lbfgs", "projected")
#: the most steps between tries by default: one factorisation costs about as much as 200
#: steps at every size measured (80 ms against 0.3-0.6 ms at 4,800 atoms, 1.4 s against
#: 5-8 ms at 72,000, 45-85 s against 0.23 s at 1.15 M)
RETRY_STEPS = 200
#: a trust-region trial is taken when the energy falls by more than this part of the model's
#: decrease
REGION_ETA = 0.1


class LeafNewton(LeafLBFGS):
    """LeafLBFGS with a Newton finish on the exact sparse Hessian (module docstring).

    Parameters
    ----------
    atoms : Atoms with a LeafCalculator, or a filter of them
        Plain Atoms (no constraints) and ``FrechetCellFilter(atoms, mask=[1, 0, 0, 0,
        0, 0])`` (the free period, :func:`aseleaf.hessian.frechet_hessian`) get the
        Newton phase; anything else runs as LeafLBFGS.
    newton_fmax : float
        Below this fmax a Newton phase is tried.
    shift : float
        The smallest μ, relative to 2𝒦/a.
    max_shift : float
        The largest μ (relative) before the run returns to L-BFGS.
    try_shift : float
        The μ (relative) of a try from L-BFGS: the Hessian is near enough positive
        definite when H + μI factors.
    trust : bool
        The Newton phase as a trust region instead of a line search: each trial is the
        Steihaug–Toint CG step on the exact (possibly indefinite) Hessian within a
        radius Δ in the norm of the kept factor (``try_shift`` or more), taken when the
        energy falls by more than ``REGION_ETA`` of the model's decrease; Δ doubles
        after a good trial on the boundary and shrinks fourfold after a poor one.
    retry : int or None
        Steps after a failed try before the next; each further failure doubles them,
        up to 16 × ``retry``.
        None: max(50, N/100) for N atoms, at most ``RETRY_STEPS``.
    newton_maxls : int
        Shrinks of a Newton step before μ is raised.
    cg_maxiter : int
        Conjugate-gradient iterations on the kept factor before a new one (0: factor
        at every Newton step).
    descent : str
        ``"lbfgs"``: LeafLBFGS's steps until the Newton phase; ``"projected"``: steps
        −(H⁺ + μI)⁻¹g, H⁺ the Hessian with each bond's negative curvature clamped
        (:func:`aseleaf.hessian.hessian` ``project=True``), whose factor is made anew
        every ``refresh`` steps and when a step fails on one ``refresh_age`` or more
        steps old, each step moving no atom more than ``descent_maxstep``.
    solver : str or None
        The sparse Cholesky back end (:mod:`aseleaf.cholesky`); None: the fastest installed.
    memory, maxstep, alpha, c1, maxls, history, restart, logfile, trajectory, **kwargs
        As for :class:`~aseleaf.optimize.LeafLBFGS`.
    """

    defaults = {**LeafLBFGS.defaults, "newton_fmax": 1e-2, "shift": 1e-9, "max_shift": 1e-3,
                "retry": None, "newton_maxls": 8, "cg_maxiter": 8, "try_shift": 1e-6,
                "trust": False, "descent": "lbfgs", "refresh": 30, "refresh_age": 2,
                "descent_maxstep": 0.5}

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None,
                 newton_fmax: float | None = None, shift: float | None = None,
                 max_shift: float | None = None, retry: int | None = None,
                 newton_maxls: int | None = None, cg_maxiter: int | None = None,
                 try_shift: float | None = None, trust: bool | None = None,
                 descent: str | None = None,
                 refresh: int | None = None, refresh_age: int | None = None,
                 descent_maxstep: float | None = None,
                 solver: str | None = None, **kwargs):
        d = self.defaults
        self.newton_fmax = float(d["newton_fmax"] if newton_fmax is None else newton_fmax)
        self.shift = float(d["shift"] if shift is None else shift)
        self.max_shift = float(d["max_shift"] if max_shift is None else max_shift)
        self.retry = None if retry is None else int(retry)  # None: set by the size, below
        self.newton_maxls = int(d["newton_maxls"] if newton_maxls is None else newton_maxls)
        self.cg_maxiter = int(d["cg_maxiter"] if cg_maxiter is None else cg_maxiter)
        self.try_shift = float(d["try_shift"] if try_shift is None else try_shift)
        self.trust = bool(d["trust"] if trust is None else trust)
        self.descent = str(d["descent"] if descent is None else descent)
        self.refresh = int(d["refresh"] if refresh is None else refresh)
        self.refresh_age = int(d["refresh_age"] if refresh_age is None else refresh_age)
        self.descent_maxstep = float(d["descent_maxstep"] if descent_maxstep is None
                                     else descent_maxstep)
        if self.descent not in DESCENTS:
            raise ValueError(f"descent must be one of {', '.join(DESCENTS)}, not "
                             f"{self.descent!r}")
        if self.refresh < 1 or self.refresh_age < 1 or not self.descent_maxstep > 0:
            raise ValueError(f"refresh and refresh_age must be ≥ 1 and descent_maxstep > 0, "
                             f"got {self.refresh}, {self.refresh_age}, {self.descent_maxstep}")
        if not (0 < self.shift <= self.max_shift) or self.newton_fmax < 0 or (
                self.retry is not None and self.retry < 0):
            raise ValueError("need 0 < shift ≤ max_shift, newton_fmax ≥ 0 and retry ≥ 0; got "
                             f"{self.shift}, {self.max_shift}, {self.newton_fmax}, {self.retry}")
        from ..cholesky import Cholesky

        self._solver = Cholesky(solver)
        self._projected_solver = Cholesky(solver)
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)

    def initialize(self) -> None:
        super().initialize()
        self.phase = 0              # 0: L-BFGS, 1: Newton
        self.mu = 0.0               # the shift of the last Newton direction (relative)
        self.next_try = 0           # the step from which a Newton phase may be tried,
        if self.retry is None:      # a try costs a factorisation: RETRY_STEPS (module)
            self.retry = min(max(50, self.optimizable.ndofs() // 300), RETRY_STEPS)
        self.gap = self.retry       # and the steps from a failed try to the next
        self.newton_steps = 0       # Newton directions taken
        self.factorizations = 0     # factorisations, failed ones included
        self.fallbacks = 0          # returns from Newton to L-BFGS
        self.cg_solves = 0          # Newton directions by CG on the kept factor
        self.stale = False          # the last CG did not converge: factor at the next
        self.delta = 0.0            # trust=True: the radius (M-norm), the model's decrease
        self.pred = self.rho = 0.0  # at the trial and the ratio of the real one to it,
        self.boundary = False       # and whether the trial is on the boundary
        self.x_f = np.zeros_like(self.x0)  # where the kept factor was made, with shift mu_f
        self.g_f = np.zeros_like(self.x0)  # and the gradient there (a filter's Hessian has it)
        self.mu_f = 0.0
        self.projected_steps = 0    # directions of the projected descent
        self.x_p = np.zeros_like(self.x0)  # where its factor was made, with shift mu_p,
        self.g_p = np.zeros_like(self.x0)
        self.mu_p = 0.0
        self.since_p = 0            # and the directions taken with it since

    # -- the Hessian ---------------------------------------------------------------
    def _hessian_available(self) -> bool:
        """Plain Atoms, or a FrechetCellFilter that frees the period alone."""
        from ..hessian import frechet_period_only

        if self._plain_atoms() is not None:
            return True
        target = getattr(self.optimizable.inner, "filterobj", None)
        return frechet_period_only(target) and isinstance(
            getattr(target.atoms, "calc", None), _leaf_calculator())

    def _hessian_at(self, x: np.ndarray, g: np.ndarray, project: bool = False,
                    csr: bool = False):
        """The Hessian at x (gradient g there) in the optimizer's coordinates: for plain
        Atoms a :class:`~aseleaf.hessian.BondHessian` (its CSR matrix with ``csr``), for the
        filter a CSR matrix."""
        from ..hessian import bond_hessian, frechet_hessian

        atoms = self._plain_atoms()
        if atoms is None:
            filt = self.optimizable.inner.filterobj
            pattern, data = self._pattern(filt.atoms, cell=True)
            return frechet_hessian(filt, g, x=x, project=project, pattern=pattern, out=data)
        h = self._hessian_blocks = bond_hessian(atoms.calc, atoms, project=project,
                                                positions=x.reshape(-1, 3),
                                                out=getattr(self, "_hessian_blocks", None))
        return self._csr(h) if csr else h

    def _csr(self, h):
        """A :class:`~aseleaf.hessian.BondHessian` as CSR (on the kept pattern); CSR as is."""
        from ..hessian import BondHessian

        if not isinstance(h, BondHessian):
            return h
        return h.tocsr(*self._pattern(self._plain_atoms(), cell=False))

    def _pattern(self, atoms, cell: bool):
        """The sheet's BondPattern and a data array for it, made once."""
        from ..hessian import bond_pattern

        pattern = getattr(self, "_hessian_pattern", None)
        if pattern is None or pattern.n_atoms != len(atoms) or pattern.cell != cell:
            pattern = self._hessian_pattern = bond_pattern(atoms.calc.lattice, cell=cell)
            self._hessian_data = pattern.empty()
        return pattern, self._hessian_data

    def _stiffness(self) -> float:
        inner = self.optimizable.inner
        target = getattr(inner, "filterobj", None)
        p = (inner.atoms if target is None else target.atoms).calc.parameters
        return 2.0 * p["K"] / p["sheet"].get("a", 1.0)

    # -- directions ----------------------------------------------------------------
    def _direction(self, new: int = -1) -> None:
        if self._newton_ready() and self._newton_direction(self.mu if self.phase else
                                                           self.shift):
            return
        if self.descent == "projected" and self._hessian_available():
            self._projected_direction()
            return
        super()._direction(new)

    def _projected_direction(self, refresh: bool = False) -> None:
        """d = −(H⁺ + μI)⁻¹g₀ with the factor of the projected Hessian H⁺ at x_p, made anew
        every ``refresh`` directions (or when asked); atoms move at most ``descent_maxstep``."""
        solver = self._projected_solver
        if refresh or self.since_p >= self.refresh or not self._kept_ready(
                solver, self.x_p, self.g_p, self.mu_p, project=True):
            h = self._hessian_at(self.x0, self.g0, project=True, csr=True)
            mu = self._factor_shifted(solver, h, self.shift, np.inf)  # H⁺ + μI: PD for μ > 0
            self.x_p[:] = self.x0
            self.g_p[:] = self.g0
            self.mu_p, self.since_p = mu, 0
        self.since_p += 1
        self.projected_steps += 1
        self.d[:] = -solver.solve(self.g0)
        self.dg0 = float(self.d @ self.g0)
        self.k = 0
        longest = float(np.sqrt(max_norm2(self.d)))
        self.stp = min(1.0, self.descent_maxstep / longest) if longest > 0 else 1.0
        _trial(self.x0, self.d, self.stp, self.x)
        self.searching, self.nls = True, 0

    def _factor_shifted(self, solver, a, mu: float, last: float) -> float | None:
        """Factor a + μ·(2𝒦/a)·I for μ, 10μ, 100μ, … (the first always, the others up to
        ``last``); the μ that was positive definite, or None."""
        scale = self._stiffness()
        while True:
            self.factorizations += 1
            if solver.factor(a, mu * scale):
                return mu
            mu *= 10.0
            if mu > last:
                return None

    def _refactor(self, a, mu: float, last: float) -> bool:
        """:meth:`_factor_shifted` into the kept factor, made at x₀; False when none."""
        mu = self._factor_shifted(self._solver, a, mu, last)
        if mu is None:
            return False
        self.x_f[:] = self.x0
        self.g_f[:] = self.g0
        self.mu_f, self.stale = mu, False
        return True

    def _kept_ready(self, solver, x: np.ndarray, g: np.ndarray, mu: float,
                    project: bool) -> bool:
        """Whether ``solver`` holds the factor kept from (x, g) with shift μ; after a resume
        (a fresh solver) it is made again there, which gives the same factor."""
        if solver.ok:
            return True
        if not mu > 0:
            return False
        self.factorizations += 1
        return solver.factor(self._hessian_at(x, g, project=project, csr=True),
                             mu * self._stiffness())

    def _newton_ready(self) -> bool:
        if not self._hessian_available():
            return False
        if self.phase == 1:
            return True
        return self.nsteps >= self.next_try and np.sqrt(max_norm2(self.g0)) < self.newton_fmax

    def _newton_direction(self, mu: float, fresh: bool = False) -> bool:
        """A Newton trial from x₀ with the smallest μ ≥ ``mu`` that factors; False: none.

        Unless ``fresh``, the system is first solved by conjugate gradients
        preconditioned by the factor kept from an earlier point (at most
        ``cg_maxiter`` iterations, to a residual min(0.1, √fmax) of |g|). When it
        does not get there its last iterate is the direction all the same, and the
        next direction factors H(x₀) + μI anew; when it meets non-positive curvature
        the factor is made anew at once.
        """
        if self.trust:
            return self._region_direction(fresh)
        mu = max(mu, self.shift)
        scale = self._stiffness()
        d = None
        kept = not (fresh or self.stale) and self.phase == 1 and self.cg_maxiter > 0 and \
            self._kept_ready(
            self._solver, self.x_f, self.g_f, self.mu_f, project=False)  # before h: one buffer
        h = self._hessian_at(self.x0, self.g0)
        if kept:
            tol = min(0.1, float(np.sqrt(np.sqrt(max_norm2(self.g0)))))
            d, converged = _pcg(h, mu * scale, -self.g0, self._solver.solve, tol,
                                self.cg_maxiter)
            self.cg_solves += d is not None
            self.stale = not converged  # a direction all the same; the next one factors
        if d is None:
            if self.phase == 0:  # a try: one factorisation tells whether H is near PD
                mu = max(mu, self.try_shift)
            if not self._refactor(self._csr(h), mu, mu if self.phase == 0 else self.max_shift):
                return self._leave_newton()
            mu = self.mu_f
            d = -self._solver.solve(self.g0)
        dg = float(d @ self.g0)
        if not dg < 0:
            return self._leave_newton()
        longest = float(np.sqrt(max_norm2(d)))
        self.phase, self.mu, self.k = 1, mu, 0   # the L-BFGS history starts afresh after
        self.newton_steps += 1
        self.d[:] = d
        self.dg0 = dg
        self.stp = min(1.0, self.maxstep / longest) if longest > 0 else 1.0
        _trial(self.x0, self.d, self.stp, self.x)
        self.searching, self.nls = True, 0
        return True

    def _region_direction(self, fresh: bool = False) -> bool:
        """A trust-region trial from x₀ (``trust=True``): Steihaug–Toint CG on the exact
        Hessian H(x₀), preconditioned by the kept factor M = H(x_f) + μI and within
        |d|_M ≤ Δ; a direction of negative curvature is followed to the boundary. The
        factor is made anew (μ ≥ ``try_shift``) when entering, when CG ran out of
        ``cg_maxiter`` iterations or needed more than half of them, and on ``fresh``."""
        entering = self.phase == 0
        kept = not (entering or fresh or self.stale) and self._kept_ready(
            self._solver, self.x_f, self.g_f, self.mu_f, project=False)  # before h: one buffer
        h = self._hessian_at(self.x0, self.g0)
        if not kept:  # the smallest μ ≥ try_shift, from a tenth of the last, that factors
            mu = self.try_shift if entering else max(self.mu_f / 10.0, self.try_shift)
            if not self._refactor(self._csr(h), mu, self.max_shift):
                return self._leave_newton()
        if entering:  # Δ: the Newton step on M, cut to maxstep, measured in M's norm
            d0 = -self._solver.solve(self.g0)
            longest = float(np.sqrt(max_norm2(d0)))
            cut = min(1.0, self.maxstep / longest) if longest > 0 else 1.0
            self.delta = cut * float(np.sqrt(max(-(d0 @ self.g0), 0.0)))
        tol = min(0.1, float(np.sqrt(np.sqrt(max_norm2(self.g0)))))
        d, end, iters = _steihaug(h, self.g0, self._solver.solve, self.delta, tol,
                                  self.cg_maxiter)
        self.cg_solves += 1
        self.stale = end == "maxiter" or (end == "interior" and 2 * iters > self.cg_maxiter)
        self.boundary = end != "interior"
        self.pred = -float(d @ self.g0 + 0.5 * (d @ (h @ d)))  # the model's decrease
        if not self.pred > 0:
            return self._leave_newton()
        self.phase, self.k = 1, 0
        self.newton_steps += 1
        self.d[:] = d
        self.dg0 = float(d @ self.g0)
        self.stp = 1.0
        _trial(self.x0, self.d, 1.0, self.x)
        self.searching, self.nls = True, 0
        return True

    def _acceptable(self, f: float) -> bool:
        """Armijo's test; for a trust-region trial ρ = (E₀ − f)/(the model's decrease) > η,
        ρ taken as 1 (or 0) when that decrease is below the energy's rounding."""
        if not (self.trust and self.phase == 1):
            return super()._acceptable(f)
        tol = 4 * np.finfo(float).eps * abs(self.f0)
        if self.pred <= 100.0 * tol:
            self.rho = 1.0 if f <= self.f0 + tol else 0.0
        else:
            self.rho = (self.f0 - f) / self.pred
        return self.rho > REGION_ETA

    def _leave_newton(self) -> bool:
        """Back to (or on with) L-BFGS; a history dropped in the Newton phase starts afresh."""
        if self.phase == 1:
            self.fallbacks += 1
            self.k = 0
            self.gap = self.retry
        elif self.descent == "lbfgs":  # a failed try: wait twice as long, up to 16 retries
            self.gap = min(2 * self.gap, 16 * self.retry)  # (a projected step costs more)
        self.phase = 0
        self.next_try = self.nsteps + self.gap
        return False

    def _accept(self, f: float, g: np.ndarray, pair: bool) -> None:
        if self.trust and self.phase == 1 and pair:  # the radius follows the model's fit
            if self.rho < 0.25:
                self.delta *= 0.25
            elif self.rho > 0.75 and self.boundary:
                self.delta *= 2.0
        elif self.phase == 1 and self.nls == 0 and self.stp == 1.0:
            self.mu = max(self.mu / 10.0, self.shift)  # a full step taken: trust it more
        super()._accept(f, g, pair)

    def _shrink(self, f: float, g: np.ndarray) -> None:
        if self.trust and self.phase == 1:  # a rejected trust-region trial: Δ/4, from x₀
            self.delta *= 0.25
            rejected = self.nls + 1
            if rejected > self.newton_maxls:
                self._leave_newton()
                super()._direction()
                return
            if self._region_direction():
                self.nls = rejected
            else:
                super()._direction()
            return
        if self.phase == 0 and self.descent == "projected" and self.nls == 0 \
                and self.since_p >= self.refresh_age:  # an old factor's step failed: renew it
            self._projected_direction(refresh=True)
            return
        if self.phase == 1 and self.nls + 1 > self.newton_maxls:
            self.nls = 0
            if self._newton_direction(10.0 * self.mu, fresh=True):
                return
            super()._direction()
            return
        super()._shrink(f, g)


def _pcg(h, beta: float, b: np.ndarray, precondition, tol: float, maxiter: int):
    """(x, converged): x with |(h + βI)x − b| ≤ tol·|b| by preconditioned CG, or its last
    iterate after ``maxiter`` iterations (still a descent direction for the quadratic:
    CG's iterates lower it monotonically from x = 0); (None, False) on a direction of
    non-positive curvature."""
    x = np.zeros_like(b)
    r = b.copy()
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    bound = tol * float(np.linalg.norm(b))
    for _ in range(maxiter):
        q = h @ p + beta * p
        curvature = float(p @ q)
        if not curvature > 0:
            return None, False
        alpha = rz / curvature
        x += alpha * p
        r -= alpha * q
        if np.linalg.norm(r) <= bound:
            return x, True
        z = precondition(r)
        rz, rz_old = float(r @ z), rz
        p = z + (rz / rz_old) * p
    return x, False


def _steihaug(h, g: np.ndarray, precondition, delta: float, tol: float, maxiter: int):
    """(d, end, iterations): the Steihaug–Toint CG minimiser of gᵀd + ½dᵀhd over |d|_M ≤ δ,
    M the preconditioner (``precondition`` applies M⁻¹; Conn, Gould & Toint, Trust-Region
    Methods, Alg. 7.5.1). ``end`` is "interior" (|hd + g| ≤ tol·|g|), "boundary",
    "curvature" (a direction of non-positive curvature, followed to the boundary) or
    "maxiter" (the last iterate)."""
    d = np.zeros_like(g)
    r = -g
    z = precondition(r)
    p = z.copy()
    rz = float(r @ z)
    dmd = dmp = 0.0          # |d|²_M, dᵀMp
    pmp = rz                 # |p|²_M
    bound = tol * float(np.linalg.norm(g))

    def to_boundary():
        disc = dmp * dmp + pmp * (delta * delta - dmd)
        return d + ((-dmp + np.sqrt(max(disc, 0.0))) / pmp) * p

    for k in range(maxiter):
        hp = h @ p
        curvature = float(p @ hp)
        if not curvature > 0:
            return to_boundary(), "curvature", k + 1
        alpha = rz / curvature
        if dmd + 2.0 * alpha * dmp + alpha * alpha * pmp >= delta * delta:
            return to_boundary(), "boundary", k + 1
        d = d + alpha * p
        dmd += 2.0 * alpha * dmp + alpha * alpha * pmp
        r = r - alpha * hp
        if np.linalg.norm(r) <= bound:
            return d, "interior", k + 1
        z = precondition(r)
        rz, rz_old = float(r @ z), rz
        beta = rz / rz_old
        dmp = beta * (dmp + alpha * pmp)
        pmp = rz + beta * beta * pmp
        p = z + beta * p
    return d, "maxiter", maxiter


def _leaf_calculator():
    from ..calculator import LeafCalculator

    return LeafCalculator
