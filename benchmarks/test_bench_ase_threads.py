"""Plain ASE optimizers on an aseleaf sheet, as README's snippet runs them (issue 22, item 1).

The 4,800-atom strip of Fig. `strip_comparison` (200 × 12 × 2, √g_xx = 1 − y/63.66,
period 150) from Eq. `vectors`, then ASE's own optimizer with a trajectory, to fmax 1e-3:

    atoms = aseleaf.strip(200, 12, "1 - y/63.66", period=150.0, start="analytic")
    FIRE(atoms, trajectory="fire.traj").run(fmax=1e-3)

for LBFGS and FIRE, each three ways in this one process:

* ``as README``: the snippet as it is (BLAS threads as aseleaf leaves them:
  :mod:`aseleaf.threads` holds BLAS to one thread once a sheet exists);
* ``limits(1)``: the same inside ``threadpool_limits(1, user_api="blas")``;
* ``all cores``: the same inside ``threadpool_limits(os.cpu_count())``, which
  is what the snippet ran with before :mod:`aseleaf.threads`, for its first
  :data:`ALL_CORES_STEPS` steps.

The first two alternate :data:`ROUNDS` times and the faster run of each is
kept (the machine is shared, and the first run of a process is slower);
``all cores`` runs once.

Printed: ms per step (the optimizer's ``run`` over its steps; building the
sheet is outside it) and the ratios to ``limits(1)``. Target: ``as README``
within 1.3× of ``limits(1)`` for both. ``python benchmarks/test_bench_ase_threads.py``
prints it; ``python -m pytest benchmarks/test_bench_ase_threads.py -s`` runs it under
pytest-benchmark (one round; not a timed test).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import time
from pathlib import Path

import aseleaf

FMAX = 1e-3
TARGET = 1.3
#: runs of ``as README`` and of ``limits(1)``, alternated; the faster of each is kept
ROUNDS = 3
#: the ``all cores`` reference stops here (its LBFGS took 86 s to fmax 1e-3 under load; ASE's
#: LBFGS grows dearer per step as its history fills, so the cut makes it look cheaper)
ALL_CORES_STEPS = 60


def snippet(optimizer: str, folder: Path, steps: int | None = None) -> dict:
    """README's snippet with ``optimizer`` (``steps``: at most that many): its ms per step,
    steps and energy."""
    from ase import optimize

    atoms = aseleaf.strip(200, 12, "1 - y/63.66", period=150.0, start="analytic")
    atoms.get_forces()  # kernels compiled and bonds built outside the timing
    opt = getattr(optimize, optimizer)(atoms, trajectory=str(folder / f"{optimizer}.traj"),
                                       logfile=None)
    t = time.perf_counter()
    opt.run(fmax=FMAX, **({} if steps is None else {"steps": steps}))
    wall = time.perf_counter() - t
    return {"ms_per_step": 1e3 * wall / max(opt.nsteps, 1), "steps": opt.nsteps,
            "energy": float(atoms.get_potential_energy()), "wall_s": wall}


def compare(optimizers=("LBFGS", "FIRE"), rounds: int = ROUNDS) -> dict:
    """{optimizer: {way: run}} for the three ways of the module docstring: ``as README`` and
    ``limits(1)`` alternated ``rounds`` times (the faster run of each kept: the machine is
    shared), ``all cores`` once."""
    from threadpoolctl import threadpool_limits

    ways = {"as README": contextlib.nullcontext,
            "limits(1)": lambda: threadpool_limits(limits=1, user_api="blas"),
            "all cores": lambda: threadpool_limits(limits=os.cpu_count(), user_api="blas")}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in optimizers:
            out[name] = {}
            for k in range(rounds):
                for way, limits in ways.items():
                    if way == "all cores" and k:
                        continue
                    with limits():
                        r = snippet(name, Path(tmp), ALL_CORES_STEPS if way == "all cores"
                                    else None)
                    best = out[name].get(way)
                    if best is None or r["ms_per_step"] < best["ms_per_step"]:
                        out[name][way] = r
    return out


def report(runs: dict) -> str:
    lines = []
    for name, by_way in runs.items():
        base = by_way["limits(1)"]["ms_per_step"]
        for way, r in by_way.items():
            lines.append(f"{name:>6} {way:>10}: {r['ms_per_step']:7.2f} ms/step  "
                         f"{r['steps']:5d} steps  {r['wall_s']:6.2f} s  E = {r['energy']:.6f}  "
                         f"ratio to limits(1) {r['ms_per_step'] / base:5.2f}")
        ratio = by_way["as README"]["ms_per_step"] / base
        lines.append(f"{name:>6}: as README / limits(1) = {ratio:.2f} (target ≤ {TARGET}) -> "
                     f"{'met' if ratio <= TARGET else 'NOT met'}")
    return "\n".join(lines)


def test_ase_optimizers_as_readme_runs_them(benchmark):
    runs = benchmark.pedantic(compare, rounds=1, iterations=1)
    benchmark.extra_info.update(runs=runs)
    print("\n" + report(runs))


if __name__ == "__main__":
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores, shared)")
    print(report(compare()))
    print(f"load average {os.getloadavg()[0]:.2f}")
