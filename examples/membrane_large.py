"""Fig. `Membrane_setup` scaled up f times in each direction: does the cascade go on?

    python examples/membrane_large.py OUT [--factor 4] [--coarse TRAJ] [--fmax 1e-3]
                                          [--steps N] [--optimizer NAME] [--report-only]

The sheet is (600 f) × (60 f) × 2 atoms (f = 4: 2400 × 240 × 2 = 1.15 M) under
√g_xx = 0.7e^(−y/12f) + 0.3e^(−y/36f), the period set by the same rule as at
full size (the far side at its rest length, :class:`Setup.period`). It starts

* from ``--coarse TRAJ``, a relaxed full-size sheet (e.g. the last frame of
  ``aseleaf paper Membrane_setup --out DIR``'s ``DIR/Membrane_setup.traj``)
  scaled up f times by the ``refine`` start (:func:`aseleaf.starts.refine`):
  the full-size shape carries over its stretching and bending, and the
  relaxation adds what a sheet f times larger does differently;
* or, without ``--coarse``, from the figure's wave start (6 and 2 waves per
  period for the two terms).

It is relaxed with ``--optimizer`` (default: relax()'s default) to ``--fmax``,
checkpointed every 500 steps in ``OUT/large.npz`` (rerun the same command to
resume), with a trajectory frame every 2000 steps. At the end (or with
``--report-only`` on what is there) it prints the energy, steps and wall
time and the generations: the height's Fourier amplitudes per mode (waves
per period) against material y, side by side with the coarse sheet's at
y/f scaled by f (the refine start's shape), and writes ``OUT/membrane_large.{json,csv,png}``.
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

import numpy as np

import aseleaf
from aseleaf import mesh, starts
from aseleaf.figures.membrane_setup import Setup, _sheet
from aseleaf.io import write_json_atomic

MODES = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32)


amplitudes = mesh.height_modes  # (y_j, amplitude_jm), modes per period


def build(setup: Setup, coarse: Path | None):
    """The large sheet in its start: the refined coarse sheet, or the wave start."""
    if coarse is None:
        return _sheet(setup)
    atoms = aseleaf.strip(setup.nx, setup.ny, setup.metric(), period=setup.period, origin="edge")
    atoms.positions = starts.positions(atoms, "refine", coarse=str(coarse))
    return atoms


def report(atoms, setup: Setup, coarse: Path | None, out: Path, run: dict) -> dict:
    """Energy, generations (printed, JSON, CSV) and the figure of the relaxed large sheet."""
    y_j, amp_jm = amplitudes(atoms)
    f = setup.scale
    sheets = [("large", y_j, amp_jm)]
    if coarse is not None:
        c = aseleaf.load(coarse)
        cy_j, camp_jm = amplitudes(c)
        # scaled up f times, as the refine start lays it: what differs is the large sheet's own
        sheets.append(("coarse × f", cy_j * f, camp_jm * f))
        run["coarse_energy"] = float(c.get_potential_energy())
    print(f"large sheet {len(atoms):,} atoms: E = {run['energy']:.4f}, fmax {run['fmax']:.2e}, "
          f"{run['steps']:,} steps, {run['wall_s_total']:.0f} s")
    rows = []
    for name, yy, amp in sheets:
        print(f"{name}: height amplitude / a by mode (waves per period), y in large-sheet a")
        print("   y / a  " + "".join(f"  m={m:<4d}" for m in MODES))
        for j in range(0, len(yy), max(1, len(yy) // 12)):
            print(f"  {yy[j]:6.1f}  " + "".join(f"{amp[j, m]:7.2f}" for m in MODES))
        rows += [{"sheet": name, "y": float(yy[j]),
                  **{f"m{m}": float(amp[j, m]) for m in range(1, 65)}} for j in range(len(yy))]
    strongest = [int(np.argmax(amp_jm[j, 1:]) + 1) for j in range(len(y_j))]
    run["strongest_mode_by_row"] = strongest
    run["rows_y"] = [float(v) for v in y_j]
    with open(out / "membrane_large.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    write_json_atomic(out / "membrane_large.json", run)
    _figure(atoms, sheets, out / "membrane_large.png", run)
    print(f"-> {out / 'membrane_large.png'}, .json, .csv")
    return run


def _figure(atoms, sheets, path: Path, run: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nx, ny, _, _, _ = mesh.grid_shape(atoms)
    xyz = mesh.vertices(atoms).reshape(ny, nx + 1, 3)
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(13, 4.5), constrained_layout=True)
    im = a0.imshow(xyz[:, :nx, 2], origin="lower", aspect="auto", cmap="RdBu_r",
                   extent=(0, nx, 0, ny))
    fig.colorbar(im, ax=a0, label="height z / a")
    a0.set_xlabel("column (material x / a)")
    a0.set_ylabel("row (edge at 0)")
    a0.set_title(f"{len(atoms):,} atoms, E = {run['energy']:.1f}, fmax {run['fmax']:.1e}")
    for (name, yy, amp), style in zip(sheets, ("-", "--"), strict=False):
        for m, color in zip((2, 6, 12, 24), ("C0", "C1", "C2", "C3"), strict=True):
            a1.semilogy(yy, np.maximum(amp[:, m], 1e-4), style, color=color,
                        label=f"{name} m={m}")
    a1.set_xlabel("material y / a of the large sheet")
    a1.set_ylabel("height amplitude / a")
    a1.set_title("generations: mode amplitudes (waves per period) against y")
    a1.legend(ncol=2, fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--factor", type=int, default=4, help="size factor f (default 4)")
    p.add_argument("--coarse", type=Path, help="relaxed full-size sheet to refine from")
    p.add_argument("--fmax", type=float, default=1e-3)
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--optimizer", default=None,
                   help="an optimizer of aseleaf.optimize.registry.OPTIMIZERS (default: relax()'s)")
    p.add_argument("--report-only", action="store_true")
    a = p.parse_args(argv)
    if a.factor < 1:
        p.error(f"--factor must be ≥ 1, not {a.factor}")
    if a.coarse is not None and not a.coarse.is_file():
        p.error(f"--coarse {a.coarse}: no such file")
    setup = Setup(nx=600 * a.factor, ny=60 * a.factor, scale=float(a.factor))
    a.out.mkdir(parents=True, exist_ok=True)
    ck, traj = a.out / "large.npz", a.out / "large.traj"
    if a.report_only:  # the trajectory's last frame; the wall time from the checkpoint
        from aseleaf import checkpoint
        from aseleaf.calculator import fmax

        atoms = aseleaf.load(traj)
        wall = checkpoint.load(ck)["wall_s"] if ck.is_file() else float("nan")
        run = {"energy": float(atoms.get_potential_energy()), "fmax": fmax(atoms.get_forces()),
               "steps": int(atoms.info.get("step", -1)), "wall_s_total": float(wall)}
    else:
        t0 = time.perf_counter()
        atoms = build(setup, a.coarse)
        print(f"built {len(atoms):,} atoms (start: "
              f"{'refine ' + str(a.coarse) if a.coarse else 'waves'}) in "
              f"{time.perf_counter() - t0:.1f} s; E = {atoms.get_potential_energy():.4f}; period "
              f"{setup.period:.4f}; ASELEAF_THREADS={os.environ.get('ASELEAF_THREADS', '1')}",
              flush=True)
        opt = {} if a.optimizer is None else {"optimizer": a.optimizer}
        r = aseleaf.relax(atoms, fmax=a.fmax, steps=a.steps, checkpoint=ck, resume=ck.is_file(),
                          **opt,
                          trajectory=traj, traj_interval=2000, checkpoint_interval=500,
                          progress=True)
        run = {"energy": r.energy, "fmax": r.fmax, "steps": r.steps, "converged": r.converged,
               "wall_s_total": r.wall_s_total, "optimizer": r.optimizer}
    run.update(atoms=len(atoms), factor=a.factor, period=setup.period,
               start="refine" if a.coarse else "waves", coarse=str(a.coarse) if a.coarse else None,
               load=os.getloadavg())
    report(atoms, setup, a.coarse, a.out, run)
    return 0 if run.get("converged", True) else 1


if __name__ == "__main__":
    raise SystemExit(main())
