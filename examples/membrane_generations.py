"""Beyond the paper: which generations of waves give Fig. `Membrane_setup` its lowest energy?

    python examples/membrane_generations.py --out DIR [--quick] [--waves 9,3 6,2 ...]
                                            [--png PATH] [--csv PATH]

The energy landscape of the 600 × 60 × 2 sheet has many minima: where a
relaxation ends depends on where it starts. Each run here starts the sheet
with every row at its rest length (:func:`aseleaf.starts.waves`),
the fast term 0.7e^(−y/12) of the metric folded into m_fast waves per period
and the slow term 0.3e^(−y/36) into m_slow (one generation per term; m_fast =
m_slow is one generation), relaxes it with FIRE at the paper's metric to fmax
1e-3, and records the energy and the waves it ends with: the two strongest
height modes at the edge (y ≈ 0) and at mid-width (y ≈ w/2). The ramped start
(``start="ramp"``, the metric grown in 24 stages) is run too, for comparison.

Each run lives in DIR/<name>/ and is resumable; finished runs are read back,
so the scan can be stopped and started again. Results go to DIR/generations.csv
(one row per run) and DIR/generations.png (energy against the waves).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from aseleaf.figures import membrane_setup as ms  # noqa: E402

# one wave per period (m = 1) cannot take up the edge's 12-fold excess without loops many
# periods high: a 2,1 start began at E ≈ 1e6 and was still at 2e5 after 8,000 FIRE steps
WAVES = ["9,9", "9,3", "6,6", "6,2", "4,2"]
QUICK_WAVES = ["3,1", "2,1"]
FIELDS = ["name", "start", "m_fast", "m_slow", "energy", "fmax", "converged", "steps", "wall_s",
          "edge_modes", "mid_modes", "edge_rms", "mid_rms"]


def run(out: Path, setup: ms.Setup, name: str) -> dict:
    """Relax one start (resuming its folder) and summarise it."""
    atoms, state = ms.run(out / name, setup)
    edge, mid = ms.waves(atoms, rows=(0, setup.ny // 2), top=2)
    waves = setup.start == "waves"  # the ramp has no wave numbers
    return {"name": name, "start": setup.start, "m_fast": setup.waves[0] if waves else "",
            "m_slow": setup.waves[1] if waves else "",
            "energy": float(atoms.get_potential_energy()),
            "fmax": state["history"][-1]["fmax"], "converged": bool(state.get("converged")),
            "steps": state["steps"], "wall_s": state["wall_s"],
            "edge_modes": " ".join(map(str, edge["modes"])),
            "mid_modes": " ".join(map(str, mid["modes"])), "edge_rms": edge["rms_height"],
            "mid_rms": mid["rms_height"]}


def plot(rows: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    waves = [r for r in rows if r["start"] == "waves"]
    label = [f"{r['m_fast']}/{r['m_slow']}" for r in waves]
    ax.bar(range(len(waves)), [float(r["energy"]) for r in waves], color="C0")
    ax.set_xticks(range(len(waves)), label)
    for r in rows:
        if r["start"] == "ramp":
            ax.axhline(float(r["energy"]), color="C3", ls="--", lw=1,
                       label=f"ramped metric (24 stages): {float(r['energy']):.1f}")
    for i, r in enumerate(waves):
        ax.annotate(f"{r['edge_modes']} | {r['mid_modes']}", (i, float(r["energy"])),
                    ha="center", va="bottom", fontsize=7)
    ax.set(xlabel="start: waves per period of the fast / slow term",
           ylabel=r"relaxed energy / $\mathcal{K}a^3$",
           title="Fig. Membrane_setup: energy of the relaxed sheet by start\n"
                 "(labels: two strongest modes at the edge | at mid-width, relaxed)")
    if any(r["start"] == "ramp" for r in rows):
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("membrane-generations"))
    ap.add_argument("--quick", action="store_true", help="the 120 × 20 sheet, two starts")
    ap.add_argument("--waves", nargs="*", help="m_fast,m_slow pairs (default: a set of 5)")
    ap.add_argument("--no-ramp", action="store_true", help="skip the ramped start")
    ap.add_argument("--png", type=Path, help="also write the plot here")
    ap.add_argument("--csv", type=Path, help="also write the table here")
    args = ap.parse_args(argv)
    base = ms.QUICK if args.quick else ms.FULL
    pairs = args.waves or (QUICK_WAVES if args.quick else WAVES)
    setups = {}
    for text in pairs:
        try:
            m_fast, m_slow = (int(v) for v in text.split(","))
        except ValueError:
            ap.error(f"--waves takes pairs m_fast,m_slow of integers, e.g. 9,3; got {text!r}")
        setups[f"waves_{m_fast}_{m_slow}"] = dataclasses.replace(base, waves=(m_fast, m_slow))
    if not args.no_ramp:
        setups["ramp"] = dataclasses.replace(base, start="ramp")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, setup in setups.items():
        rows.append(run(args.out, setup, name))
        print(json.dumps(rows[-1]), flush=True)
    for path in [args.out / "generations.csv"] + ([args.csv] if args.csv else []):
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=FIELDS)
            writer.writeheader()
            writer.writerows(rows)
    for path in [args.out / "generations.png"] + ([args.png] if args.png else []):
        path.parent.mkdir(parents=True, exist_ok=True)
        plot(rows, path)


if __name__ == "__main__":
    main()
