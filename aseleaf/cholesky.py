"""Sparse Cholesky factors of a shifted Hessian, H + βI, analysed once per sparsity pattern.

Two back ends, the first one importable wins:

* ``"cholmod"``: SuiteSparse's CHOLMOD (supernodal, METIS/AMD ordering)
  through scikit-sparse. The symbolic analysis is done once per pattern and
  every later factorisation reuses it (``cholesky_inplace(A, beta)``).
  Measured on the 72,000-atom Fig. `Membrane_setup` sheet (216,000 unknowns,
  6.4 M non-zeros, 2 cores, OpenBLAS): analyse 1.4 s, factor 1.4–1.6 s,
  solve 0.095 s; MKL PARDISO (pypardiso) took 2.3 s and 0.22 s.
* ``"superlu"``: SciPy's SuperLU in symmetric mode (no pivoting off the
  diagonal, so the pivots are those of LDLᵀ and H + βI is positive definite
  exactly when they all are). Always there; several times slower at scale,
  so it is the fallback for machines without scikit-sparse.

A failed factorisation (not positive definite) returns False and leaves the
factor unusable until the next success; the caller raises β.
"""

from __future__ import annotations

import functools
import os
import warnings

import numpy as np
import scipy.sparse as sp

__all__ = ["Cholesky", "BACKENDS", "default_backend"]

BACKENDS = ("cholmod", "superlu")
#: BLAS threads of a factorisation (ASELEAF_FACTOR_THREADS; default: every core)
THREADS = int(os.environ.get("ASELEAF_FACTOR_THREADS", "0")) or os.cpu_count() or 1


def default_backend() -> str:
    """The sparse Cholesky back end to use by default.

    Returns
    -------
    str
        ``"cholmod"`` when scikit-sparse imports, else ``"superlu"``.
    """
    try:
        import sksparse.cholmod  # noqa: F401
    except ImportError:
        return "superlu"
    return "cholmod"


class Cholesky:
    """Factors of A + βI for symmetric A of one sparsity pattern.

    :meth:`~Cholesky.solve` applies the inverse; ``factorizations`` and
    ``analyses`` count the work done.

    Parameters
    ----------
    backend : {"cholmod", "superlu"}, optional
        CHOLMOD (scikit-sparse; the pattern is analysed once and re-factored)
        or SciPy's SuperLU; default :func:`default_backend`.

    Raises
    ------
    ValueError
        For an unknown back end.

    Examples
    --------
    >>> import scipy.sparse as sp
    >>> chol = Cholesky()
    >>> chol.factor(sp.csr_matrix([[2.0, 1.0], [1.0, 2.0]]))
    True
    >>> print(chol.solve([3.0, 3.0]))
    [1. 1.]
    """

    def __init__(self, backend: str | None = None):
        self.backend = default_backend() if backend is None else backend
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, "
                             f"not {self.backend!r}")
        self._factor = None
        self._pattern: tuple[np.ndarray, np.ndarray] | None = None
        self.ok = False
        self.factorizations = self.analyses = 0

    def factor(self, a: sp.spmatrix, beta: float = 0.0) -> bool:
        """Factor a + βI (a symmetric, CSR or CSC); True when it is positive definite.

        BLAS may use every core here, whatever limit the caller set for its own
        small vector operations (:func:`aseleaf.relax` holds BLAS to one thread):
        the supernodal factorisation is dense-matrix work (measured: 80 ms on 2
        threads against 190 ms on one for the quick Fig. `Membrane_setup` sheet).
        """
        a = a if sp.isspmatrix_csc(a) else sp.csc_matrix(
            (a.data, a.indices, a.indptr), shape=a.shape)  # symmetric: CSR of a is CSC of aᵀ
        self.factorizations += 1
        self.ok = False
        with _controller().limit(limits=THREADS, user_api="blas"):
            if self.backend == "cholmod":
                return self._cholmod(a, float(beta))
            return self._superlu(a, float(beta))

    def _cholmod(self, a: sp.csc_matrix, beta: float) -> bool:
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, analyze

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # CholmodTypeConversionWarning on int32 indices
            if self._factor is None or not _same_pattern(self._pattern, a):
                self._factor = analyze(a, mode="supernodal")
                self._pattern = (a.indptr.copy(), a.indices.copy())
                self.analyses += 1
            try:
                self._factor.cholesky_inplace(a, beta=beta)
            except CholmodNotPositiveDefiniteError:
                return False
        self.ok = True
        return True

    def _superlu(self, a: sp.csc_matrix, beta: float) -> bool:
        from scipy.sparse.linalg import splu

        m = a + beta * sp.identity(a.shape[0], format="csc") if beta else a
        try:
            lu = splu(m, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
        except RuntimeError:  # exactly singular
            return False
        if not np.all(lu.U.diagonal() > 0):
            return False
        self._factor = lu
        self.analyses += 1
        self.ok = True
        return True

    def solve(self, b: np.ndarray) -> np.ndarray:
        """(A + βI)⁻¹ b with the last successful factor."""
        if not self.ok:
            raise RuntimeError("no positive definite factor to solve with")
        if self.backend == "cholmod":
            return self._factor(b)
        return self._factor.solve(b)


@functools.cache
def _controller():
    """threadpoolctl's view of the loaded BLAS, made once (a fresh one per call costs ms),
    after CHOLMOD's BLAS (Debian's OpenBLAS, not NumPy's) is loaded."""
    from threadpoolctl import ThreadpoolController

    default_backend()  # imports scikit-sparse when it is there

    return ThreadpoolController()


def _same_pattern(pattern, a: sp.csc_matrix) -> bool:
    indptr, indices = pattern
    return (len(indices) == len(a.indices) and np.array_equal(indptr, a.indptr)
            and np.array_equal(indices, a.indices))
