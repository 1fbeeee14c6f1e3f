"""Fig. `composite_strip`: the Fig. `strip_comparison` strip with λ and L three times as long.

The paper relaxed it to 4.08 𝒦a³ < 3 × 1.37 and read that as a hint that
periodic solutions do not minimise the energy. Here it is relaxed from three
starts: three short analytic waves (Eq. `vectors`), one long Euler–Lagrange
wave (Eq. `VAR4` with θf = 3π, the same √g0 = 4/3), and flat with noise. The
summary compares each with three times the one-period energy.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import plots, starts, strips
from ..relax import relax


def make(out: Path, quick: bool = False) -> dict:
    """Relax the 3λ, 3L strip from its starts and draw the lowest (Fig. `composite_strip`).

    The one-period strip (Fig. `strip_comparison`) is relaxed from the
    analytic start, then the long strip from three short analytic waves (Eq.
    `vectors`), one long Euler–Lagrange wave (Eq. `VAR4`, θf = 3π) and, unless
    ``quick``, flat with noise; each run's trajectory is written, and the
    lowest is rendered to composite_strip.png and .pdf.

    Parameters
    ----------
    out : pathlib.Path
        The folder to write into (it must exist).
    quick : bool, default False
        fmax 1e-2 in at most 3,000 steps (else 1e-4 in 40,000), no flat start.

    Returns
    -------
    dict
        ``one_period`` (its relax result), ``three_times_one_period`` (𝒦a³),
        ``euler_lagrange_long_wave``, ``paper`` (4.08 and 3 × 1.37), ``runs``
        (each start's result and whether it is below three times one period),
        ``lowest``, ``headline`` and ``files``.
    """
    s3 = strips.PaperStrip(periods=3)
    fmax, steps = (1e-2, 3000) if quick else (1e-4, 40_000)
    one = strips.sheet()
    r1 = relax(one, fmax=fmax, steps=steps, initial="analytic", progress=False)
    long_wave = strips.euler_lagrange(s3, waves=1)
    shapes = {"three short waves": lambda at: starts.analytic(at, n_periods=3),
              "one long Euler-Lagrange wave": lambda at: strips.el_positions(at, long_wave, s3)}
    if not quick:
        shapes["flat + noise"] = None
    summary = {"one_period": r1.todict(), "three_times_one_period": 3 * r1.energy,
               "euler_lagrange_long_wave": long_wave.todict(),
               "paper": {"composite": 4.08, "three_times_one_period": 3 * 1.37}, "runs": {}}
    files, best = [], None
    for label, start in shapes.items():
        at = strips.sheet(s3)
        if start is not None:
            at.positions = start(at)
        name = label.replace(" ", "_").replace("+", "and").replace("-", "_")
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
    note = plots.quick_note(quick, r.fmax, r.converged, target=1e-4)
    summary["headline"] = (f"3λ, 3L: lowest E = {r.energy:.6f} K a^3 from {label}"
                           + (f" ({note})" if note else ""))
    for suffix in (".png", ".pdf"):
        files.append(plots.render_sheet(r.atoms, out / f"composite_strip{suffix}",
                                        title=f"3λ, 3L from {label}: E = {r.energy:.4f} K a³"
                                        + (f"\n{note}" if note else "")))
    summary["files"] = [str(f) for f in files]
    return summary
