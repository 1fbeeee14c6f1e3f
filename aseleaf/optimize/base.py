"""OneCallOptimizer: an ASE Optimizer whose step loop asks for the energy and forces once a step.

The base of aseleaf's own optimizers (:mod:`aseleaf.optimize.lbfgsb`,
:mod:`aseleaf.optimize.lbfgs`, :mod:`aseleaf.optimize.newton`). They run in
ASE's own step loop (``Optimizer.irun``); what keeps that loop at one
calculator call a step is the optimizable, :class:`OncePerPoint`.
"""

from __future__ import annotations

import os

import numpy as np
from ase.optimize.optimize import DEFAULT_MAX_STEPS, OptimizableAtoms, Optimizer
from ase.utils.abc import Optimizable

from ..kernels.arrays import max_norm2

__all__ = ["OneCallOptimizer", "OncePerPoint"]


class OncePerPoint(Optimizable):
    """An ASE optimizable that fetches the gradient and energy once per point.

    ASE's step loop asks its optimizable for the gradient three times a step
    (in ``step``, for the log line, for the convergence test) and for the
    energy twice (in ``step`` and for the log line), each a state check of
    the calculator (and for plain Atoms two copies of 3N doubles); from the
    second time on these are the same numbers. Here the first request after
    :meth:`set_x` asks the inner optimizable (or for plain Atoms under a
    LeafCalculator the calculator itself: one energy request, which computes
    the forces with it, and −F negated into one reused buffer) and keeps the
    gradient and energy until the next :meth:`set_x` or :meth:`forget`.

    So whatever moves the atoms must do it through :meth:`set_x`, or call
    :meth:`forget` afterwards: :class:`OneCallOptimizer` forgets at the start
    of each ``run``/``irun``, and a caller that moves the atoms between the
    yields of ``irun`` must call ``opt.optimizable.forget()``.

    Parameters
    ----------
    inner : ase.utils.abc.Optimizable
        What ASE would optimize (``atoms.__ase_optimizable__()``).
    """

    def __init__(self, inner: Optimizable):
        self.inner = inner
        self._gradient_n: np.ndarray | None = None  # −F at the current point, or None
        self._value: float | None = None            # the energy there, or None
        self._buffer_n: np.ndarray | None = None    # where −F goes for plain Atoms
        self.atoms = None
        self.forget()

    def forget(self) -> None:
        """Drop the kept gradient and energy (the next request asks the calculator again).

        Also looks again at whether the target is plain Atoms (no constraints)
        under a LeafCalculator, for which the fast path is taken.
        """
        from ..calculator import LeafCalculator

        inner = self.inner
        plain = type(inner) is OptimizableAtoms and not inner.atoms.constraints and isinstance(
            inner.atoms.calc, LeafCalculator)
        self.atoms = inner.atoms if plain else None
        self._gradient_n = self._value = None

    # -- the point -----------------------------------------------------------------
    def ndofs(self) -> int:
        return self.inner.ndofs()

    def get_x(self) -> np.ndarray:
        return self.inner.get_x()

    def set_x(self, x: np.ndarray) -> None:
        """Move to x (for plain Atoms one copy into the positions, where ASE makes two)."""
        self._gradient_n = self._value = None
        if self.atoms is None:
            self.inner.set_x(x)
        else:
            np.copyto(self.atoms.arrays["positions"], x.reshape(-1, 3))

    def iterimages(self):
        return self.inner.iterimages()

    # -- what is asked of the calculator, once per point -----------------------------
    def get_gradient(self) -> np.ndarray:
        """The gradient (−F flat) at the current point; the same array until :meth:`set_x`.

        The caller must not write into it (aseleaf's steps copy what they keep).
        """
        if self._gradient_n is None:
            if self.atoms is None:
                self._gradient_n = self.inner.get_gradient()
            else:
                self._fetch_plain()
        return self._gradient_n

    def get_value(self) -> float:
        """The energy at the current point (``free_energy`` where ASE would take it)."""
        if self._value is None:
            if self.atoms is None:
                self._value = float(self.inner.get_value())
            else:
                self._fetch_plain()
        return self._value

    def _fetch_plain(self) -> None:
        """Energy and −F of plain Atoms by one request (the forces come with the energy)."""
        atoms = self.atoms
        # a LeafCalculator sets free_energy = energy: this is ASE's force-consistent energy too
        self._value = float(atoms.calc.get_property("energy", atoms))
        forces_n = atoms.calc.results["forces"].reshape(-1)
        if self._buffer_n is None or len(self._buffer_n) != len(forces_n):
            self._buffer_n = np.empty(len(forces_n))
        self._gradient_n = np.negative(forces_n, out=self._buffer_n)

    # -- ASE's convergence measure, by one compiled pass -----------------------------
    def gradient_norm(self, gradient) -> float:
        """ASE's measure, max over atoms of |gradient_atom| (the inner one's, if its own)."""
        if type(self.inner).gradient_norm is not Optimizable.gradient_norm:
            return self.inner.gradient_norm(gradient)
        g_n = np.ascontiguousarray(gradient, dtype=np.float64).reshape(-1)
        return float(np.sqrt(max_norm2(g_n)))

    def converged(self, gradient, fmax: float) -> bool:
        if type(self.inner).converged is not Optimizable.converged:
            return self.inner.converged(gradient, fmax)
        return self.gradient_norm(gradient) < fmax


class OneCallOptimizer(Optimizer):
    """An ASE Optimizer whose steps cost one energy and force call each.

    The step loop is ASE's (``Optimizer.run``/``irun``: logging, observers,
    ``trajectory=``, ``fmax`` and ``steps`` as in ASE); ``self.optimizable``
    is the target's optimizable wrapped in :class:`OncePerPoint`, so the
    loop's repeated requests for the gradient and energy of one point ask the
    calculator once (for plain Atoms ASE's loop makes four state checks a
    step). Subclasses implement ``step(f=None)`` as ASE's optimizers do:
    ``f`` the forces at the current point, or None to ask the optimizable;
    they read the energy from ``self.optimizable.get_value()`` and move by
    ``self.optimizable.set_x``.

    Parameters
    ----------
    atoms : Atoms or a filter
        What to optimize (``atoms.__ase_optimizable__()``).
    restart, logfile, trajectory, **kwargs
        As for :class:`ase.optimize.optimize.Optimizer`; with ``logfile=None``
        (or ``os.devnull``) the log line is not even computed.
    """

    def __init__(self, atoms, restart=None, logfile="-", trajectory=None, **kwargs):
        super().__init__(atoms, restart=restart, logfile=logfile, trajectory=trajectory,
                         **kwargs)
        if logfile is None or getattr(logfile, "name", logfile) == os.devnull:
            self.logfile = None  # ASE's log() then writes nothing; ours skips the line too
        self.optimizable = OncePerPoint(self.optimizable)

    def run(self, fmax: float = 0.05, steps: int = DEFAULT_MAX_STEPS) -> bool:
        """ASE's ``run``, after :meth:`OncePerPoint.forget` (the atoms may have moved)."""
        self.optimizable.forget()
        return super().run(fmax=fmax, steps=steps)

    def irun(self, fmax: float = 0.05, steps: int = DEFAULT_MAX_STEPS):
        """ASE's ``irun``, after :meth:`OncePerPoint.forget` (the atoms may have moved)."""
        self.optimizable.forget()
        yield from super().irun(fmax=fmax, steps=steps)

    def gradient(self, f=None) -> np.ndarray:
        """The gradient step(f) works with: −f flat for forces f, else the optimizable's."""
        if f is None:
            return self.optimizable.get_gradient()
        return -np.asarray(f, dtype=np.float64).reshape(-1)

    def _plain_atoms(self):
        """The Atoms when the target is plain Atoms, unconstrained, under a LeafCalculator."""
        return self.optimizable.atoms

    def log(self, gradient) -> None:
        """ASE's log line; without a log nothing (ASE computes its fmax and E even then)."""
        if self.logfile is not None:
            super().log(gradient)
