"""Second order against first: LeafNewton and LeafLBFGS from the same start, in one process.

Cases (issue 21's targets):

* ``strip``: the strip_comparison strip (examples/strip_comparison.toml, 4,800 atoms)
  from Eq. `vectors`: LeafNewton to fmax 1e-8 in no more wall time than LeafLBFGS
  to 1e-4;
* ``quick``: the quick Fig. `Membrane_setup` sheet (4,800 atoms) from the waves
  start: fmax 1e-4 at E ≤ 4.22 in at most 3× LeafLBFGS's wall time to 1e-4;
* ``full``: Fig. `Membrane_setup` (72,000 atoms, waves start): fmax 1e-4 at an
  energy no higher than LeafLBFGS's in no more wall time, then 1e-8 in at most twice;
* ``trumpet``: Fig. `trumpet` (b) (24,000 atoms, taper start): as ``full``;
* ``quick_contact``: the quick sheet with self-contact on, read as ``quick`` (the
  overlapping atoms show what a lower energy without contact is bought with).

Each row is one optimizer driven as relax() drives it (BLAS held to one thread),
with the steps, wall time and energy at the first step below fmax 1e-4 and at
the end, the Newton and descent counts, the overlapping atoms
(:func:`aseleaf.contact.overlaps`) and λ_min of the end state
(:func:`aseleaf.stability.stability`, timed apart). Also: the Hessian assembly
against one energy + forces call, and the lowest six eigenpairs, on the Fig. 1
sheet (``assembly``, ``stability``).

``python benchmarks/test_bench_newton.py [strip quick full trumpet assembly stability[=STATE]]``
prints them (default: strip quick assembly); ``python -m pytest
benchmarks/test_bench_newton.py`` runs strip and quick under pytest-benchmark.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

import aseleaf
from aseleaf.calculator import fmax as _fmax

TARGETS = {"quick_energy": 4.22, "quick_ratio": 3.0}


def _strip():
    sys.path.insert(0, os.path.dirname(__file__))
    from test_bench_optimizer import strip

    at = strip()
    from aseleaf.relax import initial_positions

    at.positions, at.cell, _ = initial_positions(at, "analytic", seed=0, noise=1e-3)
    return at


def _membrane(full: bool, contact: bool = False):
    from dataclasses import replace

    from aseleaf.contact import resolve
    from aseleaf.figures import membrane_setup as ms

    setup = ms.FULL if full else ms.QUICK
    at = ms._sheet(replace(setup, contact=resolve(True)) if contact else setup)
    at.get_forces()
    return at


def _trumpet():
    from aseleaf.metric import Inverse

    at = aseleaf.cylinder(300, 40, Inverse(0.5), noise=1e-2, seed=0, start="taper")
    at.get_forces()
    return at


SHEETS = {"strip": _strip, "quick": lambda: _membrane(False), "full": lambda: _membrane(True),
          "trumpet": _trumpet, "quick_contact": lambda: _membrane(False, contact=True)}


def run(make, name: str, fmax: float, steps: int = 300_000, **kwargs) -> dict:
    """One optimizer from a fresh sheet: the first step below 1e-4 and the end."""
    from threadpoolctl import threadpool_limits

    from aseleaf.contact import overlaps
    from aseleaf.optimize.registry import OPTIMIZERS
    from aseleaf.stability import stability
    from aseleaf.warmup import compile_kernels

    at = make()
    compile_kernels(at, name, False, aseleaf.relax, announce=False)  # not in the timing
    opt = OPTIMIZERS[name].load()(at, logfile=None, **kwargs)
    first = None
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        for converged in opt.irun(fmax=fmax, steps=steps):
            f = _fmax(at.calc.results["forces"])
            if first is None and f < 1e-4:
                first = (opt.nsteps, time.perf_counter() - t0, at.calc.results["energy"])
            if converged:
                break
    wall = time.perf_counter() - t0
    t1 = time.perf_counter()
    st = stability(at, k=1)
    row = {"name": name + (f" {kwargs}" if kwargs else ""), "steps": opt.nsteps, "wall_s": wall,
           "energy": float(at.get_potential_energy()), "fmax": _fmax(at.get_forces()),
           "first_1e-4": first, "lambda_min": st.lowest, "stability_s": time.perf_counter() - t1,
           "overlaps": overlaps(at)}
    for key in ("newton_steps", "projected_steps", "factorizations", "cg_solves", "fallbacks"):
        if hasattr(opt, key):
            row[key] = getattr(opt, key)
    return row


#: LeafNewton's trust-region Newton phase as measured against the line search
TRUST = {"trust": True, "cg_maxiter": 30}
#: runs of each row, the fastest kept: single runs of the strip's 0.2-0.4 s vary by 1.6x here
REPEAT = {"strip": 7}


def case(sheet: str, newton_fmax: float = 1e-8, projected: bool | None = None) -> list[dict]:
    """LeafLBFGS to 1e-4, then LeafNewton (line search, trust region, and on the quick sheet
    the projected descent) to ``newton_fmax``."""
    make = SHEETS[sheet]
    repeat = REPEAT.get(sheet, 1)

    def best(*args, **kwargs):  # the fastest of ``repeat`` runs (the machine is shared)
        return min((run(make, *args, **kwargs) for _ in range(repeat)),
                   key=lambda r: r["wall_s"])

    rows = [best("LeafLBFGS", 1e-4), best("LeafNewton", newton_fmax),
            best("LeafNewton", newton_fmax, **TRUST)]
    if projected if projected is not None else sheet in ("quick",):
        rows.append(run(make, "LeafNewton", newton_fmax, descent="projected"))
    return rows


def line(r: dict) -> str:
    first = r["first_1e-4"]
    at = (f"fmax<1e-4 at {first[0]} steps, {first[1]:.2f} s, E = {first[2]:.6f}; "
          if first else "")
    counts = ", ".join(f"{k} {r[k]}" for k in ("newton_steps", "projected_steps",
                                               "factorizations", "cg_solves") if k in r)
    return (f"{r['name']:>36}: {at}end {r['steps']} steps, {r['wall_s']:.2f} s, "
            f"E = {r['energy']:.9f}, fmax {r['fmax']:.1e}, λ_min {r['lambda_min']:.2e} "
            f"({r['stability_s']:.1f} s), {r['overlaps']} overlaps" + (f"; {counts}" if counts
                                                                      else ""))


def verdicts(sheet: str, rows: list[dict]) -> list[str]:
    base = rows[0]
    out = []
    for r in rows[1:]:
        first = r["first_1e-4"]
        if sheet == "strip":
            ok = r["fmax"] <= 1e-8 and r["wall_s"] <= base["wall_s"]
            out.append(f"{r['name']}: 1e-8 in {r['wall_s'] / base['wall_s']:.2f}× LeafLBFGS's "
                       f"wall to 1e-4 (target ≤ 1) -> {'met' if ok else 'NOT met'}")
        elif sheet in ("quick", "quick_contact"):
            ratio = first[1] / base["wall_s"]
            ok = first[2] <= TARGETS["quick_energy"] and ratio <= TARGETS["quick_ratio"]
            out.append(f"{r['name']}: fmax 1e-4 at E = {first[2]:.6f} (target ≤ 4.22) in "
                       f"{ratio:.2f}× LeafLBFGS's wall (target ≤ 3) -> "
                       f"{'met' if ok else 'NOT met'}")
        else:
            ok1 = first[2] <= base["energy"] and first[1] <= base["wall_s"]
            ok2 = r["fmax"] <= 1e-8 and r["wall_s"] <= 2 * base["wall_s"]
            out.append(f"{r['name']}: 1e-4 at E = {first[2]:.6f} vs {base['energy']:.6f} in "
                       f"{first[1] / base['wall_s']:.2f}× (target ≤ 1) -> "
                       f"{'met' if ok1 else 'NOT met'}; 1e-8 in "
                       f"{r['wall_s'] / base['wall_s']:.2f}× (target ≤ 2) -> "
                       f"{'met' if ok2 else 'NOT met'}")
    return out


def assembly(repeat: int = 20) -> dict:
    """The Hessian's assembly against one energy + forces call, on the Fig. 1 sheet: bond by
    bond (:class:`~aseleaf.hessian.BondHessian`, what LeafNewton's CG products use) and as
    the CSR matrix a factorisation needs; and the two products H·v."""
    from aseleaf.hessian import bond_hessian, bond_pattern

    at = _membrane(True)
    calc = at.calc
    pattern = bond_pattern(calc.lattice)
    data = pattern.empty()
    blocks = bond_hessian(calc, at)
    csr = blocks.tocsr(pattern, data)
    v = np.random.default_rng(0).standard_normal(csr.shape[0])
    x0 = at.positions.copy()
    t_ef, t_b, t_h, t_bv, t_hv = [], [], [], [], []

    def timed(times, f):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)

    for k in range(repeat):
        at.positions = x0 + 1e-9 * k
        timed(t_ef, at.get_forces)
        timed(t_b, lambda: bond_hessian(calc, at, out=blocks))
        timed(t_h, lambda: bond_hessian(calc, at, out=blocks).tocsr(pattern, data))
        timed(t_bv, lambda: blocks @ v)
        timed(t_hv, lambda: csr @ v)
    ef, b, h, bv, hv = (float(np.median(t)) for t in (t_ef, t_b, t_h, t_bv, t_hv))
    return {"energy_forces_ms": 1e3 * ef, "bond_hessian_ms": 1e3 * b, "ratio": b / ef,
            "csr_hessian_ms": 1e3 * h, "csr_ratio": h / ef, "bond_matvec_ms": 1e3 * bv,
            "csr_matvec_ms": 1e3 * hv, "nnz": pattern.nnz}


def stability_fig1(state: str | None = None) -> dict:
    """The lowest six eigenpairs of the Hessian of the relaxed Fig. 1 sheet: positions from
    ``state`` (a .npy of positions or a trajectory), else LeafLBFGS's fmax 1e-4 state from
    the waves start (the figure's run, ~5 min)."""
    from aseleaf.stability import stability

    at = _membrane(True)
    if state is None:
        from threadpoolctl import threadpool_limits

        from aseleaf.optimize import LeafLBFGS

        with threadpool_limits(limits=1, user_api="blas"):
            LeafLBFGS(at, logfile=None).run(fmax=1e-4, steps=100_000)
    elif state.endswith(".npy"):
        at.positions = np.load(state)
    else:
        at.positions = aseleaf.load(state).positions
    t = time.perf_counter()
    st = stability(at, k=6)
    return {"wall_s": time.perf_counter() - t, "eigenvalues": st.eigenvalues.tolist(),
            "fmax": _fmax(at.get_forces())}


def test_strip(benchmark):
    rows = benchmark.pedantic(case, args=("strip",), rounds=1, iterations=1)
    benchmark.extra_info["rows"] = rows
    print("\n" + "\n".join(map(line, rows)) + "\n" + "\n".join(verdicts("strip", rows)))


def test_quick(benchmark):
    rows = benchmark.pedantic(case, args=("quick",), rounds=1, iterations=1)
    benchmark.extra_info["rows"] = rows
    print("\n" + "\n".join(map(line, rows)) + "\n" + "\n".join(verdicts("quick", rows)))


if __name__ == "__main__":
    wanted = [a for a in sys.argv[1:] if not a.startswith("-")] or ["strip", "quick",
                                                                     "assembly"]
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared)", flush=True)
    for what in wanted:
        if what == "assembly":
            r = assembly()
            print(f"assembly: {r}\nbond-by-bond assembly {r['ratio']:.1f}× one energy + forces "
                  f"call (target ≤ 5) -> {'met' if r['ratio'] <= 5 else 'NOT met'}", flush=True)
        elif what.startswith("stability"):  # stability or stability=STATE.npy|.traj
            state = what.partition("=")[2] or None
            print(f"stability: {stability_fig1(state)}", flush=True)
        else:
            rows = case(what)
            print(f"--- {what}\n" + "\n".join(map(line, rows)) + "\n"
                  + "\n".join(verdicts(what, rows)), flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")
