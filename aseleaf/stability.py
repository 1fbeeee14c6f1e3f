"""Is a relaxed sheet a minimum? The lowest eigenpairs of the exact Hessian.

:func:`stability` finds the ``k`` lowest eigenvalues of ∂²E/∂x∂x
(:mod:`aseleaf.hessian`, unprojected) by shift-invert Lanczos
(``scipy.sparse.linalg.eigsh``) on a sparse Cholesky factor of H − σI
(:mod:`aseleaf.cholesky`), σ just below the lowest eigenvalue, so that the
eigenvalues nearest σ are the lowest. The rigid motions, whose eigenvalues
are zero at a minimum and only perturbed by the residual forces elsewhere,
are taken out first: the eigenpairs are those of PHP, with P the projector off
the rigid modes (3 translations and 3 rotations of a free sheet or a
cylinder; 3 translations and the rotation about x of an x-periodic strip,
whose period c = λx̂ no rotation but that one leaves alone), exactly, by a
low-rank (Woodbury) correction of the factor (``_off_rigid_inverse``). Eigenvalues are
in 𝒦/a (energy per a²); a state is a minimum when the lowest is above
−``tol``·2𝒦/a, a saddle otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from .errors import InputError

__all__ = ["Stability", "stability", "rigid_modes", "mode_shape"]


@dataclass
class Stability:
    """The lowest non-rigid eigenpairs of the Hessian at a state.

    Attributes
    ----------
    eigenvalues : numpy.ndarray
        (k,) ascending, in 𝒦/a.
    modes : numpy.ndarray
        (k, N, 3) unit eigenvectors.
    rigid : numpy.ndarray
        The Rayleigh quotients of the orthonormal rigid modes (≈ 0).
    minimum : bool
        Whether eigenvalues[0] > −tol·2𝒦/a.
    tol : float
        The tolerance of ``minimum``, in units of 2𝒦/a.
    sigma : float
        The shift of the last (successful) factorisation of H − σI.
    """

    eigenvalues: np.ndarray
    modes: np.ndarray = field(repr=False)
    rigid: np.ndarray
    minimum: bool
    tol: float
    sigma: float

    @property
    def lowest(self) -> float:
        """λ_min, the lowest non-rigid eigenvalue."""
        return float(self.eigenvalues[0])

    def describe(self, atoms) -> str:
        """One line: minimum or saddle, λ_min and where its mode lives on the sheet."""
        kind = "a minimum" if self.minimum else "a saddle"
        return (f"{kind}: lowest non-rigid eigenvalue of the Hessian {self.lowest:.3e} 𝒦/a "
                f"({len(self.rigid)} rigid modes removed); its mode: {self.lowest_mode(atoms)}")

    def lowest_mode(self, atoms) -> str:
        """Where the lowest mode lives (:func:`mode_shape`)."""
        return mode_shape(atoms, self.modes[0])


def rigid_modes(atoms) -> np.ndarray:
    """Orthonormal rigid-motion modes: translations, and the rotations the cell allows.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet; with ``pbc[0]`` (an x-periodic strip) only the rotation about x is kept.

    Returns
    -------
    numpy.ndarray
        (n, 3N), orthonormal rows: n = 6, or 4 for an x-periodic strip.

    Examples
    --------
    >>> from ase import Atoms
    >>> rigid_modes(Atoms("H3", positions=[[0, 0, 0], [1, 0, 0], [0, 1, 0.5]])).shape
    (6, 9)
    """
    x = atoms.positions - atoms.positions.mean(0)
    n = len(atoms)
    modes = []
    for axis in range(3):
        t = np.zeros((n, 3))
        t[:, axis] = 1.0
        modes.append(t.ravel())
    axes = (0,) if atoms.pbc[0] else (0, 1, 2)
    for axis in axes:
        r = np.zeros((n, 3))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        r[:, i], r[:, j] = -x[:, j], x[:, i]
        modes.append(r.ravel())
    q, _ = np.linalg.qr(np.array(modes).T)
    return q.T


def stability(atoms, k: int = 6, tol: float = 1e-6, backend: str | None = None,
              project_rigid: bool = True) -> Stability:
    """The ``k`` lowest non-rigid eigenpairs of the Hessian of ``atoms`` (LeafCalculator).

    σ starts at −tol·2𝒦/a and moves down tenfold until H − σI factors
    (positive definite), so every eigenvalue is above σ.

    Parameters
    ----------
    atoms : ase.Atoms
        A sheet with its :class:`~aseleaf.calculator.LeafCalculator`.
    k : int
        How many eigenpairs, 1 ≤ k < 3N − 6.
    tol : float
        A state is a minimum when λ_min > −tol·2𝒦/a.
    backend : str, optional
        The sparse Cholesky of :class:`aseleaf.cholesky.Cholesky`; default the best installed.
    project_rigid : bool
        Take the rigid modes out first (:func:`rigid_modes`).

    Returns
    -------
    Stability
        The eigenpairs, ascending, and whether the state is a minimum.

    Raises
    ------
    InputError
        Without a LeafCalculator, or for a bad ``k``.

    Examples
    --------
    The flat, unstressed sheet is a minimum (its bending modes cost nothing
    to second order in the flat state, so λ_min ≈ 0):

    >>> from aseleaf import strip
    >>> s = stability(strip(nx=6, ny=3, metric="1"), k=2)
    >>> s.minimum, len(s.rigid)
    (True, 6)
    """
    from scipy.sparse.linalg import LinearOperator, eigsh

    from .calculator import LeafCalculator
    from .cholesky import Cholesky
    from .hessian import hessian

    if not isinstance(getattr(atoms, "calc", None), LeafCalculator):
        raise InputError("stability() needs Atoms with a LeafCalculator attached")
    n3 = 3 * len(atoms)
    if not (isinstance(k, int) and 1 <= k < n3 - 6):
        raise InputError(f"k must be an integer from 1 to {n3 - 7}, got {k!r}")
    p = atoms.calc.parameters
    scale = 2.0 * p["K"] / p["sheet"].get("a", 1.0)
    h = hessian(atoms.calc, atoms)
    chol = Cholesky(backend)
    sigma = -tol * scale
    while not chol.factor(h, -sigma):
        sigma *= 10.0
    r = rigid_modes(atoms) if project_rigid else np.zeros((0, n3))
    inverse = _off_rigid_inverse(h, sigma, r, chol.solve)
    op = LinearOperator((n3, n3), matvec=lambda v: inverse(v.ravel()), dtype=float)
    v0 = inverse(np.random.default_rng(0).standard_normal(n3))
    _, vecs = eigsh(sp.csr_matrix(h), k=k, sigma=sigma, which="LM", OPinv=op, v0=v0)
    vecs /= np.linalg.norm(vecs, axis=0)
    lam = np.einsum("ik,ik->k", vecs, h @ vecs)  # Rayleigh quotients: exact for eigenvectors
    order = np.argsort(lam)
    lam, vecs = lam[order], vecs[:, order]
    rigid = np.einsum("ki,ki->k", r, (h @ r.T).T)
    return Stability(eigenvalues=lam, modes=vecs.T.reshape(k, len(atoms), 3), rigid=rigid,
                     minimum=bool(lam[0] > -tol * scale), tol=tol, sigma=sigma)


def _off_rigid_inverse(h, sigma: float, r: np.ndarray, solve):
    """v ↦ P(PHP − σI)⁻¹Pv, P = I − RᵀR off the rigid modes R (rows orthonormal).

    PHP = H − U M Uᵀ with U = [Rᵀ, HRᵀ] and M = [[−C, I], [I, 0]], C = RHRᵀ, a
    correction of rank 2r to H, so with the factor of B = H − σI, Woodbury gives
    (PHP − σI)⁻¹ = B⁻¹ + B⁻¹U (M⁻¹ − UᵀB⁻¹U)⁻¹ UᵀB⁻¹, M⁻¹ = [[0, I], [I, C]]:
    the eigenpairs of PHP off the rigid modes exactly, at any state (H and P
    commute only at a stationary point).
    """
    def off(v):
        return v - r.T @ (r @ v)

    if len(r) == 0:
        return solve
    w = (h @ r.T)
    u = np.hstack([r.T, w])
    c = r @ w
    n = len(r)
    m_inv = np.block([[np.zeros((n, n)), np.eye(n)], [np.eye(n), c]])
    bu = np.column_stack([solve(u[:, i]) for i in range(2 * n)])
    small = np.linalg.inv(m_inv - u.T @ bu)

    def inverse(v):
        y = solve(off(v))
        return off(y + bu @ (small @ (u.T @ y)))

    return inverse


def mode_shape(atoms, mode_i3: np.ndarray) -> str:
    """Where a mode lives, in words.

    Parameters
    ----------
    atoms : ase.Atoms
        The sheet with its LeafCalculator.
    mode_i3 : numpy.ndarray
        (N, 3) a mode.

    Returns
    -------
    str
        The material y of the mode's weight centre and its spread, and its
        strongest wave number along x (periods of the strip) in z.
    """
    from .lattice import material_positions

    spec = atoms.calc.lattice.spec
    X, _ = material_positions(spec)
    w = (mode_i3**2).sum(1)
    w = w / w.sum()
    y0 = float(w @ X[:, 1])
    dy = float(np.sqrt(w @ (X[:, 1] - y0) ** 2))
    z = mode_i3[:, 2].reshape(spec.layers * spec.ny, spec.nx)
    amp = np.abs(np.fft.rfft(z, axis=1)).sum(0)
    m = int(np.argmax(amp[1:]) + 1) if len(amp) > 1 else 0
    return f"centred at material y = {y0:.3g} a (spread {dy:.2g} a), wave number {m} along x"
