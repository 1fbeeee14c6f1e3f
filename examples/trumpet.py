"""Fig. `trumpet`: cylinders at and far above the Gauss–Bonnet bound (Sec. II, Eq. `G-B6`).

    python examples/trumpet.py --out DIR [--quick] [--ny-scan a:10,20,40 b:10,20,30]
                               [--seeds N] [--layers L]

Builds both panels with :func:`aseleaf.figures.trumpet.make` (trajectories,
PNG/PDF pictures, GLB meshes,
``summary.json``) and prints what they measured. ``--ny-scan`` also relaxes
a panel at several axial lengths (rows ny) through the panel's own stages
but without the deep one, to choose the length at which the result stops
changing, from ``--seeds`` noise seeds each (the relaxed count depends on the
seed) and with ``--layers`` layers; it writes ``ny_scan.csv`` and prints the
mean, spread and range of the counts at each length.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from aseleaf.figures import trumpet


def describe(name: str, s: dict) -> str:
    gb, pl = s["gauss_bonnet"], s["rim_planarity"]
    lines = [
        f"({name}) {s['nx']}×{s['ny']}×{s['layers']} = {s['n_atoms']} atoms, k = {s['k']:.6g}, "
        f"R∞ = {s['R_inf']:.4g}: bound {s['bound']:.4g} (at the mid-surface rim "
        f"{s['bound_mid']:.4g})",
        f"    ripples {s['ripples']} (dominant mode {s['dominant_mode']}, amplitude "
        f"{s['amplitude']:.3g} a); onset: {s['onset_ripples']} ripples at step {s['onset_step']}",
        f"    E = {s['energy']:.6g}, fmax = {s['fmax']:.2e}, {s['steps']} steps, converged "
        f"{s['converged']}, wall {s['wall_s']:.0f} s (all stages)",
        f"    rim: radius {pl['radius']:.4g}, height ptp {pl['height_ptp']:.3g}, tilt "
        f"{pl['tilt_deg']:.3g}°, splay {pl['splay']:.3f}, planar {pl['planar']}",
        f"    Gauss–Bonnet: ∫K dA = {gb['K_total']:.4f}, ∮rim κ_g = {gb['kg_rim']:.4f}, "
        f"∮far κ_g = {gb['kg_far']:.4f}, residual {gb['residual']:.1e}; metric: "
        f"{gb['K_metric']:.4f}, {gb['kg_rim_metric']:.4f}, {gb['kg_far_metric']:.4f}",
    ]
    for i, st in enumerate(s["stages"]):
        lines.append(f"    stage {i} {st['optimizer']:5s}: {st['steps']:6d} steps, E = "
                     f"{st['energy']:.6g}, fmax {st['fmax']:.1e}, ripples {st['ripples']} "
                     f"(mode {st['dominant_mode']}), rim radius {st['rim_radius']:.3g}, "
                     f"{st['wall_s']:.0f} s")
    return "\n".join(lines)


def ny_scan(out: Path, quick: bool, spec: list[str], seeds: int = 1, layers: int = 2) -> None:
    sizes = trumpet.QUICK if quick else trumpet.FULL
    nx = sizes["nx"]
    ks = {"a": 2 * math.pi / nx, "b": sizes["k_b"]}
    rows = []
    for item in spec:
        name, nys = item.split(":")
        for ny, seed in ((int(v), sd) for v in nys.split(",") for sd in range(seeds)):
            scan = dict(sizes, stages={name: sizes["stages"][name][:trumpet.PANEL_STAGE + 1]})
            sub = out / f"ny_scan_{name}{ny}_L{layers}_s{seed}"
            sub.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            _, s = trumpet.run_panel(name, nx, ny, ks[name], sub, scan, layers=layers, seed=seed)
            row = {"panel": name, "nx": nx, "ny": ny, "layers": layers, "seed": seed,
                   "bound": s["bound"],
                   "ripples": s["ripples"], "dominant_mode": s["dominant_mode"],
                   "onset_ripples": s["onset_ripples"], "amplitude": s["amplitude"],
                   "energy": s["energy"], "steps": s["steps"], "fmax": s["fmax"],
                   "converged": s["converged"], "rim_radius": s["rim_planarity"]["radius"],
                   "height_ptp": s["rim_planarity"]["height_ptp"],
                   "splay": s["rim_planarity"]["splay"], "K_total": s["gauss_bonnet"]["K_total"],
                   "kg_rim": s["gauss_bonnet"]["kg_rim"],
                   "wall_s": time.perf_counter() - t0}
            rows.append(row)
            print("ny scan", json.dumps(row, default=float), flush=True)
    with open(out / "ny_scan.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    for key in sorted({(r["panel"], r["ny"]) for r in rows}):
        n = np.array([r["ripples"] for r in rows if (r["panel"], r["ny"]) == key])
        print(f"({key[0]}) ny = {key[1]:3d}, {layers} layers: ripples {n.mean():.1f} ± "
              f"{n.std(ddof=1) if len(n) > 1 else 0.0:.1f} (range {n.min()}–{n.max()}, "
              f"{len(n)} seeds)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("trumpet-out"))
    ap.add_argument("--quick", action="store_true", help="nx = 96, under a minute")
    ap.add_argument("--ny-scan", nargs="*", default=None, metavar="PANEL:NY,NY",
                    help="e.g. a:10,20,40 b:10,20,30 (skips the figure)")
    ap.add_argument("--seeds", type=int, default=1, help="noise seeds per length (scan)")
    ap.add_argument("--layers", type=int, default=2, help="layers of the sheet (scan)")
    args = ap.parse_args()
    if args.seeds < 1 or args.layers < 2:
        ap.error(f"need --seeds ≥ 1 and --layers ≥ 2, got {args.seeds} and {args.layers}")
    args.out.mkdir(parents=True, exist_ok=True)
    if args.ny_scan is not None:
        ny_scan(args.out, args.quick, args.ny_scan, seeds=args.seeds, layers=args.layers)
        return
    t0 = time.perf_counter()
    s = trumpet.make(args.out, quick=args.quick)
    for name in ("a", "b"):
        print(describe(name, s[name]))
    print(f"wrote {len(s['files'])} files to {args.out} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
