"""Beyond the paper: the lowest state of a long strip at fixed L/λ = √g0 = 4/3.

For strips n = 1, 2, 3, ... paper periods long (L = 200n, λ = 150n, the
Fig. `strip_comparison` cross-section), compare

* n short waves: n × the relaxed one-period lattice energy;
* one long wave: the Eq. `VAR4` solution with θf = nπ (continuum, Eq. `dominant`)
  and the lattice relaxed from it (direct minimisation of Eq. `energy2`).

    python examples/long_strips.py --out DIR [--quick] [--periods 1 2 3 4 6]

Writes long_strips.csv and long_strips.png (energy per length ×200/L).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import aseleaf
from aseleaf import plots, strips


def run(periods: list[int], fmax: float, steps: int) -> list[dict]:
    one = strips.sheet()
    short = aseleaf.relax(one, fmax=fmax, steps=steps, initial="analytic", progress=False)
    rows = []
    for n in periods:
        s = strips.PaperStrip(periods=n)
        t0 = time.perf_counter()
        sol = strips.euler_lagrange(s, waves=1)
        at = strips.sheet(s)
        at.positions = strips.el_positions(at, sol, s)
        r = aseleaf.relax(at, fmax=fmax, steps=steps, initial="current", progress=False)
        row = {"periods": n, "L": s.L, "wavelength": s.period, "n_atoms": len(at),
               "n_short_waves_lattice": n * short.energy,
               "one_wave_continuum": sol.energy(), "one_wave_lattice": r.energy,
               "lattice_steps": r.steps, "lattice_fmax": r.fmax, "converged": r.converged,
               "wall_s": time.perf_counter() - t0}
        for key in ("n_short_waves_lattice", "one_wave_continuum", "one_wave_lattice"):
            row[key + "_per_200"] = row[key] * 200.0 / s.L
        rows.append(row)
        print(f"n = {n}: lattice {r.energy:.5f} ({r.steps} steps, fmax {r.fmax:.1e}), "
              f"continuum {sol.energy():.5f}, n short waves {n * short.energy:.5f}",
              file=sys.stderr, flush=True)
    return rows


def plot(rows: list[dict], out: Path) -> list[Path]:
    fig = plots.new_figure(figsize=(6.0, 4.0))
    ax = fig.subplots()
    n = [r["periods"] for r in rows]
    ax.plot(n, [r["one_wave_lattice_per_200"] for r in rows], "o-",
            label="one long wave, lattice (Eq. energy2)")
    ax.plot(n, [r["one_wave_continuum_per_200"] for r in rows], "s--",
            label="one long wave, continuum (Eq. VAR4)")
    ax.plot(n, [r["n_short_waves_lattice_per_200"] for r in rows], ":",
            label="n short waves, lattice")
    ax.set_xlabel("strip length L / 200 (= λ / 150)")
    ax.set_ylabel(r"energy × 200/L  [$\mathcal{K}a^3$]")
    ax.set_title("√g0 = L/λ = 4/3: longer waves cost less per length")
    ax.legend(fontsize=8)
    return [plots.save(fig, out / f"long_strips{s}") for s in (".png", ".pdf")]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="n = 1, 2 at fmax 1e-2")
    p.add_argument("--periods", type=int, nargs="+", default=[1, 2, 3, 4, 6])
    args = p.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    periods, fmax = ([1, 2], 1e-2) if args.quick else (args.periods, 1e-4)
    rows = run(periods, fmax=fmax, steps=60_000)
    with open(out / "long_strips.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for f in plot(rows, out):
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
