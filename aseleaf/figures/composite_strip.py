"""Fig. `composite_strip`: the Fig. `strip_comparison` strip with λ and L three times as long.

Relaxed from several starts (three short analytic waves, one long analytic
wave, flat with noise); the summary compares each energy with three times the
one-period energy (the paper: 4.08 < 3 × 1.37 𝒦a³).
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import plots, strips
from ..analytic import sheet_start
from ..relax import relax


def make(out: Path, quick: bool = False) -> dict:
    s3 = strips.PaperStrip(periods=3)
    fmax, steps = (1e-2, 3000) if quick else (1e-4, 40_000)
    one = strips.sheet()
    r1 = relax(one, fmax=fmax, steps=steps, initial="analytic", progress=False)
    starts = {"three short waves": lambda at: sheet_start(at, n_periods=3)}
    if not quick:
        starts["one long wave"] = lambda at: sheet_start(at, n_periods=1)
        starts["flat + noise"] = None
    summary = {"one_period": r1.todict(), "three_times_one_period": 3 * r1.energy,
               "paper": {"composite": 4.08, "three_times_one_period": 3 * 1.37}, "runs": {}}
    files, best = [], None
    for label, start in starts.items():
        at = strips.sheet(s3)
        if start is not None:
            at.positions = start(at)
        name = label.replace(" ", "_").replace("+", "and")
        traj = out / f"composite_{name}.traj"
        r = relax(at, fmax=fmax, steps=steps, initial="current" if start else "flat",
                  noise=0.05, trajectory=traj, traj_interval=1000, progress=False)
        summary["runs"][label] = {**r.todict(), "below_three_times_one": r.energy < 3 * r1.energy}
        print(f"composite_strip: {label}: E = {r.energy:.6f} K a^3 after {r.steps} steps "
              f"(fmax {r.fmax:.2e}, {r.wall_s:.0f} s)", file=sys.stderr, flush=True)
        files.append(traj)
        if best is None or r.energy < best[1].energy:
            best = (label, r)
    label, r = best
    summary["lowest"] = label
    for suffix in (".png", ".pdf"):
        files.append(plots.render_sheet(r.atoms, out / f"composite_strip{suffix}",
                                        title=f"3λ, 3L from {label}: E = {r.energy:.4f} K a³"))
    summary["files"] = [str(f) for f in files]
    return summary
