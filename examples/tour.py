"""A short tour of aseleaf: metric → strip → relax → mesh → picture.

    python examples/tour.py [--out out/tour] [--quick]

(``out/`` is git-ignored, so the default output stays out of the repository.)

1. A metric √g_xx(y) that makes the edge y = 0 longer than the far side
   (Eq. `linear_metric` in the paper's numerical convention, √g_xx = 1 − y/R).
2. An x-periodic two-layer strip whose period holds the far side at its rest
   length, so the edge must ripple to fit (Sec. III, Eq. `constraint2`).
3. FIRE relaxation with a trajectory (Eq. `energy2`).
4. The mid-surface as a coloured mesh (GLB, PLY, STL, OBJ) and the closed solid.
5. A lit 3-D picture, the material plane, and the convergence plot.
"""

import argparse
import json
import time
from pathlib import Path

import aseleaf
from aseleaf import mesh, plots
from aseleaf.metric import Linear


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/tour",
                        help="output folder (default: out/tour, git-ignored)")
    parser.add_argument("--quick", action="store_true", help="a small strip (seconds)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    # 1. the metric: √g_xx = 1 − y/R, the edge y = 0 longer than the far side
    nx, ny, steps = (80, 10, 1500) if args.quick else (240, 24, 20000)
    R = 4.0 * ny
    metric = Linear(sqrt_g0=1.0, R=R)
    # 2. the strip: period = the far side's rest length, L·√g_xx(y_far)
    y_far = (ny - 1) * 3**0.5 / 2
    period = nx * float(metric.sqrt_gxx(y_far))
    atoms = aseleaf.strip(nx, ny, metric, period=period, origin="edge", noise=0.02)
    print(f"{len(atoms)} atoms, period {period:.2f}, edge {1 / metric.sqrt_gxx(y_far):.3f}× "
          "longer than the far side")
    # 3. relax
    r = aseleaf.relax(atoms, fmax=1e-3, steps=steps, trajectory=out / "leaf.traj",
                      traj_interval=50, progress=not args.quick)
    note = plots.quick_note(args.quick, r.fmax, r.converged)
    print(f"relaxed: E = {r.energy:.5g} K a^3, fmax = {r.fmax:.2e} (target 1e-3), {r.steps} "
          f"steps, {r.wall_s:.1f} s" + (f"; {note}" if note else ""))
    # 4. meshes
    files = [mesh.export(out / "leaf.traj", out / "leaf.glb"),
             mesh.export(atoms, out / "leaf.ply", color_by="height"),
             mesh.export(atoms, out / "leaf_solid.stl", closed=True, color_by=None)]
    # 5. pictures
    files.append(plots.render_sheet(atoms, out / "leaf.png", color_by="height", tiles=2,
                                    axes=True, title=f"E = {r.energy:.4g} K a³"
                                    + (f" ({note})" if note else "")))
    fig = plots.new_figure(figsize=(8, 3))
    plots.material_plane(atoms, fig.add_subplot(), color_by="energy")
    files.append(plots.save(fig, out / "leaf_material.png"))
    files.append(plots.convergence(out / "leaf.traj", out / "leaf_convergence.png"))
    print(json.dumps({"files": [str(f) for f in files], "energy": r.energy, "fmax": r.fmax,
                      "converged": r.converged, "note": note, "steps": r.steps,
                      "wall_s": time.perf_counter() - t0}, indent=2))


if __name__ == "__main__":
    main()
