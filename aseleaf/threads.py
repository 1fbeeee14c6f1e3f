"""BLAS threads of a process that relaxes aseleaf sheets.

ASE's optimizers (LBFGS, FIRE, BFGS, ...) make many small NumPy calls per
step: dot products and axpys of 3N-vectors. OpenBLAS runs those on every
core, and on a small machine the thread hand-offs cost far more than the
arithmetic: README's snippet on the 4,800-atom strip took 199 ms a step of
ASE's LBFGS with OpenBLAS on both of 2 cores and 7.0 ms on one, FIRE 20.8
against 1.65 ms (``benchmarks/test_bench_ase_threads.py``, load 2.7). So the first
:class:`~aseleaf.calculator.LeafCalculator` of a process holds BLAS to
``ASELEAF_BLAS_THREADS`` threads (default 1) for the rest of the process,
and an ASE optimizer on an aseleaf sheet runs at full speed as it is.

``ASELEAF_BLAS_THREADS=0`` leaves BLAS as it was (all cores);
``threadpoolctl.threadpool_limits(n, user_api="blas")`` as a context
manager changes it for one block. The sparse Cholesky of LeafNewton sets
its own threads (:mod:`aseleaf.cholesky`, ``ASELEAF_FACTOR_THREADS``), and
Numba's kernels are not BLAS: neither is affected.
"""

from __future__ import annotations

import os

from .errors import InputError

__all__ = ["ENV", "blas_threads", "limit_blas"]

#: the environment variable: BLAS threads once a sheet exists (0: leave BLAS alone)
ENV = "ASELEAF_BLAS_THREADS"
_applied = False


def blas_threads() -> int | None:
    """The BLAS threads that ``ASELEAF_BLAS_THREADS`` asks for.

    Returns
    -------
    int or None
        The number (default 1); None for 0, which leaves BLAS at its own setting.

    Raises
    ------
    InputError
        For a value that is not a number ≥ 0.
    """
    text = os.environ.get(ENV, "1").strip()
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise InputError(f"{ENV}={text!r}: give a number of threads ≥ 1, or 0 to leave "
                         "BLAS at its own setting")
    return n or None


def limit_blas() -> None:
    """Hold every loaded BLAS to :func:`blas_threads` threads, once per process."""
    global _applied
    if _applied:
        return
    n = blas_threads()
    _applied = True
    if n is not None:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=n, user_api="blas")
