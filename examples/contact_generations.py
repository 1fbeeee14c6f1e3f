"""Fig. `Membrane_setup` with and without self-contact: energy, overlaps, generations.

    python examples/contact_generations.py WITHOUT.traj WITH.traj [--labels A B]
                                           [--modes M ...] [--png PATH] [--csv PATH]

Each argument is a relaxed Fig. `Membrane_setup` sheet (a trajectory's last
frame, e.g. ``aseleaf paper Membrane_setup --out DIR`` and ``... --contact
--start ramp --out DIR2`` write ``DIR/Membrane_setup.traj``). For each it
prints the energy split into Eq. `energy2` and the contact term
(:func:`aseleaf.mesh.contact_report`), the overlapping atoms and crossing
folds, and the height's mode amplitudes against material y (the mid-surface
rows' Fourier amplitudes, modes per period); the CSV holds one row per
(sheet, row y) with the amplitudes of modes 1–8, the PNG the amplitudes of
``--modes`` against y for both sheets (by default each sheet's two largest
at the edge: its generations).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

import aseleaf
from aseleaf import mesh

HERE = Path(__file__).resolve().parent
MODES = range(1, 9)


amplitudes = mesh.height_modes  # (y_j, amplitude_jm), modes per period


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("trajectories", nargs=2, type=Path, help="without contact, with contact")
    p.add_argument("--labels", nargs=2, default=["without contact", "with contact"])
    p.add_argument("--modes", nargs="+", type=int, choices=list(MODES),
                   help="modes to plot (default: each sheet's two largest at the edge)")
    p.add_argument("--png", type=Path, default=HERE / "output" / "contact_generations.png")
    p.add_argument("--csv", type=Path, default=HERE / "output" / "contact_generations.csv")
    a = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, sheets = [], []
    for path, label in zip(a.trajectories, a.labels, strict=True):
        atoms = aseleaf.load(path)
        report = mesh.contact_report(atoms)
        y_j, amp_jm = amplitudes(atoms)
        sheets.append((label, y_j, amp_jm))
        print(f"{label}: E = {atoms.get_potential_energy():.4f} (Eq. energy2 "
              f"{report['energy_energy2']:.4f} + contact {report['energy_contact']:.4f}), "
              f"{report['overlaps']} overlapping atoms, {report['self_intersections_far']} far "
              f"crossings; step {atoms.info.get('step')}")
        print("   y / a   " + "".join(f"  m={m:<4d}" for m in MODES))
        for j in range(0, len(y_j), max(1, len(y_j) // 8)):
            print(f"  {y_j[j]:6.1f}   " + "".join(f"{amp_jm[j, m]:7.2f}" for m in MODES))
        rows += [{"sheet": label, "y": float(y_j[j]),
                  **{f"m{m}": float(amp_jm[j, m]) for m in MODES}} for j in range(len(y_j))]
    modes = a.modes or sorted({int(m) for _, _, amp in sheets
                               for m in 1 + np.argsort(amp[0, 1:MODES[-1] + 1])[-2:]})
    fig, axes = plt.subplots(1, len(modes), figsize=(3.6 * len(modes), 4), sharey=True,
                             constrained_layout=True, squeeze=False)
    axes = axes[0]
    for (label, y_j, amp_jm), style in zip(sheets, ("-", "--"), strict=True):
        for ax, m in zip(axes, modes, strict=True):
            ax.semilogy(y_j, amp_jm[:, m], style, label=label)
            ax.set_title(f"mode {m} (waves per period)")
            ax.set_xlabel("material y / a")
    axes[0].set_ylabel("height amplitude / a")
    axes[0].legend()
    fig.suptitle("Fig. Membrane_setup: the generations with and without self-contact")
    a.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.png, dpi=120)
    with open(a.csv, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"plotted modes {', '.join(map(str, modes))} -> {a.png}, {a.csv}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
