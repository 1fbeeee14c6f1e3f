"""Speed of Eq. `energy2` on the Fig. `Membrane_setup` sheet (600 × 60 × 2 = 72,000 atoms).

Run: ``python -m pytest benchmarks -q --benchmark-columns=min,median,mean``
(not part of the test suite). Every timing is reported beside a baseline run
in the same process: the plain NumPy implementation for the kernels, a STREAM
copy for memory bandwidth. ``python benchmarks/test_bench_calculator.py``
prints the ratios and bytes per bond directly.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import aseleaf
from aseleaf import _kernels
from aseleaf.metric import Exponentials

FIG1 = Exponentials([(0.7, 12.0), (0.3, 36.0)])


def fig1_sheet():
    at = aseleaf.strip(600, 60, FIG1, period=600.0, origin="edge", noise=0.01)
    at.get_forces()  # compile and build bonds outside the timings
    return at


@pytest.fixture(scope="module")
def sheet():
    return fig1_sheet()


def _args(at):
    lat = at.calc.lattice
    return at.positions.copy(), at.cell[0].copy(), lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b


def numba_energy_forces(at):
    at.calc.reset()
    return at.get_forces()


def numpy_energy_forces(at):
    return _kernels.energy_forces_numpy(*_args(at))


def test_numba_energy_forces(benchmark, sheet):
    benchmark(numba_energy_forces, sheet)


def test_numpy_energy_forces(benchmark, sheet):
    benchmark(numpy_energy_forces, sheet)


def test_stream_copy_baseline(benchmark):
    a = np.ones(2**25)  # 256 MiB read + 256 MiB written
    b = np.empty_like(a)
    benchmark(np.copyto, b, a)


def bytes_per_bond(at) -> float:
    """Bytes the two kernel passes read and write per bond (each array touched once)."""
    lat, n = at.calc.lattice, len(at)
    ptr, nbr, bond, shift = at.calc._csr
    bond_pass = (lat.i_b.nbytes + lat.j_b.nbytes + lat.shift_b.nbytes + lat.rest2_b.nbytes
                 + lat.n_bonds * 8 + n * 24)                     # d_b written, positions read
    atom_pass = (ptr.nbytes + nbr.nbytes + bond.nbytes + shift.nbytes + len(bond) * 8
                 + n * 24 + n * 24 + n * 8)                      # d_b gathered, pos, F, e_i
    return (bond_pass + atom_pass) / lat.n_bonds


def optimizer_step_split(at, name: str, steps: int = 30) -> tuple[float, float]:
    """(calculator, optimizer) seconds per step of an ASE optimizer on ``at``."""
    from threadpoolctl import threadpool_limits

    from aseleaf.optimizers import make_optimizer

    calc_time = [0.0]
    inner = at.calc.calculate

    def timed(*a, **k):
        t = time.perf_counter()
        inner(*a, **k)
        calc_time[0] += time.perf_counter() - t

    at.calc.calculate = timed
    try:
        with threadpool_limits(1, "blas"), make_optimizer(name, at, len(at)) as opt:
            opt.run(fmax=1e-12, steps=2)  # warm up
            calc_time[0] = 0.0
            t = time.perf_counter()
            opt.run(fmax=1e-12, steps=steps)
            total = time.perf_counter() - t
    finally:
        at.calc.calculate = inner
    return calc_time[0] / steps, (total - calc_time[0]) / steps


def _best(f, *args, repeat=7):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f(*args)
        best = min(best, time.perf_counter() - t)
    return best


if __name__ == "__main__":
    import numba

    at = fig1_sheet()
    lat = at.calc.lattice
    t_nb = _best(numba_energy_forces, at)
    t_np = _best(numpy_energy_forces, at)
    a = np.ones(2**25)
    b = np.empty_like(a)
    t_copy = _best(np.copyto, b, a)
    bw = 2 * a.nbytes / t_copy
    bpb = bytes_per_bond(at)
    print(f"sheet: {len(at)} atoms, {lat.n_bonds} bonds, numba threads {numba.get_num_threads()}")
    print(f"energy+forces  numba {t_nb * 1e3:.2f} ms   numpy {t_np * 1e3:.2f} ms   "
          f"numpy/numba = {t_np / t_nb:.1f}x")
    print(f"bytes per bond {bpb:.1f} B -> {bpb * lat.n_bonds / t_nb / 1e9:.2f} GB/s achieved; "
          f"STREAM copy {bw / 1e9:.2f} GB/s; kernel at {bpb * lat.n_bonds / t_nb / bw:.0%} "
          "of copy bandwidth")
    for name in ("FIRE", "LBFGS"):
        c, o = optimizer_step_split(at, name)
        print(f"{name:>6} step: calculator {c * 1e3:.2f} ms + optimizer {o * 1e3:.2f} ms "
              f"(optimizer/calculator = {o / c:.2f})")
