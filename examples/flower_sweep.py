"""Beyond the paper: ripples at the rim of a flower against the Gauss–Bonnet bound, Eq. `G-B6`.

    python examples/flower_sweep.py --out DIR [--quick] [--series k R layers ny] [--seeds N]
                                    [--png PATH]

The paper guesses that the number of ripples is roughly |R∞ ∂√g_xx(0)/∂y|
(Sec. II) and leaves it there. Each run builds a cylinder with
√g_xx = 1/(1 + ky) (bound = R∞k), started on the tapered surface of revolution
(``start="taper"``) with seeded noise, relaxes it through
:func:`aseleaf.flower.buckle` — FIRE to fmax 1e-3, LBFGS to finish 1e-3,
then a capped "deep" LBFGS stage towards 1e-4 — and records three counts:

* ``onset_ripples``: the waves when the rim first departs from a circle
  (amplitude ≥ 0.3a), the mode the instability picks;
* ``ripples``: at fmax 1e-3 (the state a picture like Fig. `trumpet` shows);
* ``deep_ripples``: after the deep stage, where strongly buckled rims keep
  coarsening.

Series: ``k`` varies k at fixed R∞ (nx = 96); ``R`` varies R∞ (nx) at
k = 1/2, the metric of Fig. `trumpet` (b); ``layers`` repeats part of ``k``
with three layers (a thicker sheet); ``ny`` changes the axial length. Rows
are appended to ``sweep.csv`` as they finish and finished runs are skipped,
so the sweep can be run a series at a time. Every point is relaxed from
``--seeds`` noise seeds (default 3): the relaxed count depends on the seed,
so ``sweep.png`` plots the mean and spread of the counts against the bound,
with the line ripples = bound.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import aseleaf  # noqa: E402
from aseleaf import flower  # noqa: E402
from aseleaf.metric import Inverse  # noqa: E402

NX, NY = 96, 12
SERIES = {
    "k": [dict(nx=NX, ny=NY, layers=2, bound=b) for b in
          (0.5, 0.9, 1.0, 1.1, 1.5, 2.0, 3.0, 5.0, 7.64)],
    "R": [dict(nx=nx, ny=NY, layers=2, k=0.5) for nx in (48, 96, 192, 300, 377)],
    "layers": [dict(nx=NX, ny=NY, layers=3, bound=b) for b in (1.0, 2.0, 3.0, 5.0, 7.64)],
    "ny": [dict(nx=NX, ny=ny, layers=2, bound=5.0) for ny in (6, 24, 48)],
}
QUICK = {"k": [dict(nx=48, ny=8, layers=2, bound=b) for b in (0.8, 3.0)]}
STAGES = (("FIRE", 1e-3, 15_000), ("LBFGS", 1e-3, 5000), ("LBFGS", 1e-4, 3000))
QUICK_STAGES = (("FIRE", 1e-3, 2000), ("LBFGS", 1e-3, 500), ("LBFGS", 1e-4, 300))
FIELDS = ["series", "nx", "ny", "layers", "k", "R_inf", "bound", "bound_mid", "onset_ripples",
          "onset_step", "ripples", "dominant_mode", "amplitude", "rim_radius", "height_ptp",
          "splay", "K_total", "K_metric", "kg_rim", "kg_rim_metric", "energy", "fmax", "steps",
          "converged", "seed", "deep_ripples", "deep_dominant_mode", "deep_energy", "deep_fmax",
          "deep_rim_radius", "deep_steps", "wall_s"]


def run(series: str, spec: dict, stages, seed: int = 0) -> dict:
    """Relax one cylinder from noise ``seed`` and measure it."""
    nx, ny, layers = spec["nx"], spec["ny"], spec["layers"]
    R_inf = nx / (2 * math.pi)
    k = spec["k"] if "k" in spec else spec["bound"] / R_inf
    atoms = aseleaf.cylinder(nx, ny, Inverse(k), layers=layers, noise=1e-2, seed=seed,
                             start="taper")
    t0 = time.perf_counter()
    # stop after stage 1 to measure the fmax 1e-3 state, then go deep from there
    first = flower.buckle(atoms, stages=stages[:2], every=100)
    d = flower.diagnose(atoms)
    deep = flower.buckle(atoms, stages=stages[2:], every=500)
    dd = deep.stages[-1]
    gb, pl = d["gauss_bonnet"], d["rim_planarity"]
    return {
        "series": series, "nx": nx, "ny": ny, "layers": layers, "k": k, "R_inf": R_inf,
        "bound": d["bound"], "bound_mid": d["bound_mid"],
        "onset_ripples": first.onset_ripples, "onset_step": first.onset_step,
        "ripples": d["ripples"], "dominant_mode": d["dominant_mode"],
        "amplitude": d["amplitude"], "rim_radius": pl["radius"], "height_ptp": pl["height_ptp"],
        "splay": pl["splay"], "K_total": gb["K_total"], "K_metric": gb["K_metric"],
        "kg_rim": gb["kg_rim"], "kg_rim_metric": gb["kg_rim_metric"],
        "energy": first.stages[-1]["energy"], "fmax": first.stages[-1]["fmax"],
        "steps": first.steps, "converged": first.stages[-1]["converged"], "seed": seed,
        "deep_ripples": dd["ripples"], "deep_dominant_mode": dd["dominant_mode"],
        "deep_energy": dd["energy"], "deep_fmax": dd["fmax"], "deep_rim_radius": dd["rim_radius"],
        "deep_steps": deep.steps, "wall_s": time.perf_counter() - t0,
    }


def key(row: dict) -> tuple:
    return (int(row["nx"]), int(row["ny"]), int(row["layers"]), round(float(row["bound"]), 3),
            int(row.get("seed", 0)))


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def plot(rows: list[dict], path: Path) -> None:
    """Counts against the bound (left; mean over seeds, bars to the smallest and largest) and
    the onset wavelength nx·a/n along the rim (right)."""
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    groups = {
        f"k varied, nx={NX}": lambda r: r["series"] == "k",
        "R∞ varied, k=1/2": lambda r: r["series"] == "R",
        "3 layers": lambda r: r["series"] == "layers",
        f"ny ≠ {NY}": lambda r: r["series"] == "ny",
    }
    colours = dict(zip(groups, ("C0", "C1", "C3", "C2"), strict=True))
    bmax = max(float(r["bound"]) for r in rows)
    line = np.linspace(0, 1.05 * bmax, 50)
    ax.plot(line, line, color="0.5", lw=1, ls="--", label="ripples = bound")
    ax.axvline(1.0, color="0.8", lw=0.8)
    for name, pick in groups.items():
        sel = [r for r in rows if pick(r)]
        if not sel:
            continue
        points = {}
        for r in sel:  # the seeds of one point
            points.setdefault(key(r)[:4], []).append(r)
        b = np.array([float(p[0]["bound"]) for p in points.values()])
        for field, marker, label in (("onset_ripples", "^", "onset"),
                                     ("ripples", "o", "fmax 1e-3"),
                                     ("deep_ripples", "x", "deep")):
            n_ps = [[float(r[field]) for r in p] for p in points.values()]
            mean = np.array([np.mean(n) for n in n_ps])
            spread = np.array([[np.mean(n) - min(n) for n in n_ps],
                               [max(n) - np.mean(n) for n in n_ps]])
            ax.errorbar(b, mean, yerr=spread, fmt=marker, color=colours[name], ms=5,
                        mfc="none" if marker in "o^" else None, lw=0.8, capsize=2,
                        label=f"{name}: {label}")
        on = np.array([np.mean([float(r["onset_ripples"]) for r in p]) for p in points.values()])
        nx = np.array([float(p[0]["nx"]) for p in points.values()])
        ok = on > 0
        ax2.scatter(b[ok], nx[ok] / on[ok], color=colours[name], s=28, label=name)
    ax.set(xlabel="bound |R∞ ∂√g_xx(0)/∂y| (Eq. G-B6)", ylabel="ripples at the rim",
           title="√g_xx = 1/(1 + ky): ripples against the bound")
    ax.legend(fontsize=6.5, ncol=2, loc="upper left")
    ax2.set(xlabel="bound", ylabel="material wavelength at onset, nx·a / n_onset  (a)",
            title="wavelength the instability picks")
    ax2.set_ylim(bottom=0)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("flower-sweep"))
    ap.add_argument("--quick", action="store_true", help="two tiny runs, seconds")
    ap.add_argument("--series", nargs="*", default=list(SERIES), choices=list(SERIES))
    ap.add_argument("--seeds", type=int, default=3, help="noise seeds per point (default 3)")
    ap.add_argument("--png", type=Path, default=None, help="also write the plot here")
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error(f"--seeds must be at least 1, got {args.seeds}")
    args.out.mkdir(parents=True, exist_ok=True)
    table = args.out / "sweep.csv"
    rows = read_rows(table)
    done = {key(r) for r in rows}
    plan = QUICK if args.quick else {s: SERIES[s] for s in args.series}
    stages = QUICK_STAGES if args.quick else STAGES
    for series, specs in plan.items():
        for spec, seed in ((sp, sd) for sp in specs for sd in range(args.seeds)):
            R_inf = spec["nx"] / (2 * math.pi)
            bound = spec.get("bound", R_inf * spec.get("k", 0.0))
            if key({**spec, "bound": bound, "seed": seed}) in done:
                continue
            row = run(series, spec, stages, seed=seed)
            rows.append(row)
            done.add(key(row))
            new = not table.exists()
            with open(table, "a", newline="") as fh:
                writer = csv.DictWriter(fh, fieldnames=FIELDS)
                if new:
                    writer.writeheader()
                writer.writerow(row)
            print(json.dumps(row, default=float), flush=True)
    if rows:
        plot(rows, args.out / "sweep.png")
        if args.png is not None:
            args.png.parent.mkdir(parents=True, exist_ok=True)
            plot(rows, args.png)
        print(f"{len(rows)} runs in {table}; plot {args.out / 'sweep.png'}")


if __name__ == "__main__":
    main()
