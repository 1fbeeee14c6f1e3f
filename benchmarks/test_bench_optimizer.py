"""Time to solution: relax()'s default optimizer against SciPy's L-BFGS-B on a bare loop.

The strip_comparison strip (examples/strip_comparison.toml: 200 × 12 × 2 =
4,800 atoms) from Eq. `vectors` (``initial="analytic"``) to fmax 1e-4, run
in one process:

* ``relax(at, initial="analytic")`` with relax()'s default optimizer, the
  whole plumbing included (LeafCalculator, checkpoint-free Run loop, guard);
* the baseline: ``scipy.optimize.minimize(method="L-BFGS-B")`` with m = 30
  and BLAS held to one thread, driving a plain serial Numba loop over the
  same bonds (i_b, j_b, shift_b, rest2_b of ``atoms.calc.lattice``), stopped
  by the same per-atom fmax test (a callback) from the same start.

Targets (issue 12): the default no slower than the baseline, and E ≤ 1.3040.
``python benchmarks/test_bench_optimizer.py [OPTIMIZER ...]`` prints the
runs (by default relax()'s default and the proposed one, :data:`PROPOSED`)
and their ratios to the baseline;
``python -m pytest benchmarks/test_bench_optimizer.py`` runs it under
pytest-benchmark (one round each; not a timed test). The step split on the
Fig. `Membrane_setup` sheet (calculator vs optimizer time per step) is
``python benchmarks/test_bench_optimizer.py --split``.
"""

from __future__ import annotations

import inspect
import os
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

import aseleaf
from aseleaf.config import load_config
from aseleaf.relax import initial_positions

CONFIG = Path(__file__).resolve().parents[1] / "examples" / "strip_comparison.toml"
FMAX = 1e-4
E_TARGET = 1.3040


@njit(cache=True)
def serial_energy_gradient(x_n, cellx_3, i_b, j_b, shift_b, rest2_b, K, a,
                           g_n):  # pragma: no cover - numba
    """E = K/(2a) Σ (|u_b|² − r_b²)² and its gradient, one plain loop over bonds."""
    g_n[:] = 0.0
    e = 0.0
    for b in range(len(i_b)):
        i, j, s = i_b[b], j_b[b], shift_b[b]
        ux = x_n[3 * j] - x_n[3 * i] + s * cellx_3[0]
        uy = x_n[3 * j + 1] - x_n[3 * i + 1] + s * cellx_3[1]
        uz = x_n[3 * j + 2] - x_n[3 * i + 2] + s * cellx_3[2]
        d = ux * ux + uy * uy + uz * uz - rest2_b[b]
        e += d * d
        c = 2.0 * K / a * d
        g_n[3 * j] += c * ux
        g_n[3 * j + 1] += c * uy
        g_n[3 * j + 2] += c * uz
        g_n[3 * i] -= c * ux
        g_n[3 * i + 1] -= c * uy
        g_n[3 * i + 2] -= c * uz
    return K / (2.0 * a) * e


def strip():
    """The config's sheet at Eq. `vectors` (relax's initial="analytic" with its seed/noise)."""
    cfg = load_config(CONFIG)
    at = cfg.build()
    at.get_forces()  # bonds built and kernels compiled outside the timings
    return at


#: the optimizer issue 12 proposes as relax()'s default (measured beside the current one)
PROPOSED = "LeafLBFGS"


def relax_default() -> str:
    return inspect.signature(aseleaf.relax).parameters["optimizer"].default


def candidates() -> list[str]:
    return list(dict.fromkeys([PROPOSED, relax_default()]))


def run_default(at=None, optimizer: str | None = None) -> dict:
    at = strip() if at is None else at
    name = relax_default() if optimizer is None else optimizer
    t = time.perf_counter()
    r = aseleaf.relax(at, fmax=FMAX, steps=20000, optimizer=name, initial="analytic",
                      progress=False, handle_signals=False)
    wall = time.perf_counter() - t
    tag = " default" if name == relax_default() else ""
    return {"name": f"relax({name}){tag}", "wall_s": wall, "steps": r.steps, "energy": r.energy,
            "fmax": r.fmax, "converged": r.converged}


def run_scipy(at=None, m: int = 30) -> dict:
    from scipy.optimize import minimize
    from threadpoolctl import threadpool_limits

    at = strip() if at is None else at
    pos, _, _ = initial_positions(at, "analytic", seed=0, noise=1e-3)
    lat, p = at.calc.lattice, at.calc.parameters
    cellx = np.array(at.cell[0], dtype=float) if at.pbc[0] else np.zeros(3)
    K, a = float(p["K"]), float(p["sheet"].get("a", 1.0))
    args = (cellx, lat.i_b, lat.j_b, lat.shift_b, lat.rest2_b, K, a)
    g = np.empty(pos.size)
    serial_energy_gradient(pos.ravel().copy(), *args, g)  # compile outside the timing
    last = {}

    def fun(x):
        e = serial_energy_gradient(x, *args, g)
        last["e"], last["g"] = e, g
        return e, g.copy()

    def callback(intermediate_result):
        f = float(np.sqrt((last["g"].reshape(-1, 3) ** 2).sum(axis=1)).max())
        last["fmax"] = f
        if f < FMAX:
            raise StopIteration

    with threadpool_limits(limits=1, user_api="blas"):
        t = time.perf_counter()
        res = minimize(fun, pos.ravel().copy(), jac=True, method="L-BFGS-B",
                       callback=callback,
                       options={"maxcor": m, "maxiter": 20000, "maxfun": 40000, "gtol": 0.0,
                                "ftol": 0.0})
        wall = time.perf_counter() - t
    return {"name": f"scipy L-BFGS-B m={m}", "wall_s": wall, "steps": int(res.nit),
            "nfev": int(res.nfev), "energy": float(res.fun), "fmax": last.get("fmax", np.nan),
            "converged": last.get("fmax", np.inf) < FMAX}


def _line(r: dict) -> str:
    extra = f" ({r['nfev']} calls)" if "nfev" in r else ""
    return (f"{r['name']:>24}: {r['wall_s']:7.2f} s  {r['steps']:5d} steps{extra}  "
            f"E = {r['energy']:.6f}  fmax = {r['fmax']:.2e}  converged={r['converged']}")


def compare(names=None) -> tuple[list[dict], dict]:
    """(relax runs, the scipy baseline), all in this process on the same start."""
    at = strip()
    base = run_scipy(at)
    return [run_default(at, name) for name in (names or candidates())], base


def _verdict(r: dict, base: dict) -> str:
    ratio = r["wall_s"] / base["wall_s"]
    ok = ratio <= 1 and r["energy"] <= E_TARGET
    return (f"{r['name']}: wall ratio to scipy = {ratio:.2f} (target ≤ 1), E = {r['energy']:.6f} "
            f"(target ≤ {E_TARGET}) -> {'met' if ok else 'NOT met'}")


def test_default_against_scipy_lbfgsb(benchmark):
    runs, base = benchmark.pedantic(compare, rounds=1, iterations=1)
    benchmark.extra_info.update(runs=runs, scipy=base)
    print("\n" + "\n".join(_line(r) for r in [*runs, base]))
    print("\n".join(_verdict(r, base) for r in runs))


def optimizer_step_split(at, name: str, steps: int = 30) -> tuple[float, float]:
    """(calculator, rest of the step) seconds per step of optimizer ``name`` on ``at``.

    The calculator's ``calculate`` is wrapped to add up its own time; the rest
    of the step (the optimizer's arithmetic, ASE's state checks and copies) is
    the wall time of ``run`` minus that.
    """
    from aseleaf.optimize.registry import make_optimizer

    calc, spent = at.calc, [0.0]
    inner = calc.calculate

    def timed(*args, **kw):
        t0 = time.perf_counter()
        inner(*args, **kw)
        spent[0] += time.perf_counter() - t0

    calc.calculate = timed
    opt = make_optimizer(name, at, len(at))
    opt.run(fmax=1e-12, steps=5)  # past the first steps' set-up
    spent[0], n0 = 0.0, opt.nsteps
    t0 = time.perf_counter()
    opt.run(fmax=1e-12, steps=steps)
    wall, n = time.perf_counter() - t0, opt.nsteps - n0
    calc.calculate = inner
    return spent[0] / n, (wall - spent[0]) / n


def step_split(names=("LeafLBFGS", "LBFGSB", "FIRE"), steps: int = 30):
    """(calculator, optimizer) s per step on the Fig. 1 sheet, for each optimizer."""
    out = {}
    for name in names:
        at = aseleaf.strip(600, 60, "0.7*exp(-y/12) + 0.3*exp(-y/36)", period=49.0,
                           origin="edge", start="waves", modes=[(6, 0.7, 12.0), (2, 0.3, 36.0)])
        at.get_forces()
        out[name] = optimizer_step_split(at, name, steps=steps)
    return out


if __name__ == "__main__":
    print(f"load average {os.getloadavg()[0]:.2f} (2 cores shared); config {CONFIG.name}")
    if "--split" in sys.argv:
        for name, (c, o) in step_split().items():
            print(f"{name:>10} step on Fig. 1 (72,000 atoms): calculator {c * 1e3:.2f} ms + "
                  f"optimizer {o * 1e3:.2f} ms (optimizer/calculator = {o / c:.2f})")
    else:
        runs, base = compare([a for a in sys.argv[1:] if not a.startswith("-")] or None)
        for r in [*runs, base]:
            print(_line(r))
        for r in runs:
            print(_verdict(r, base))
    print(f"load average {os.getloadavg()[0]:.2f}")
