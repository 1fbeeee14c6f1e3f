"""The flower sweep's database against the table the serial script wrote, point by point.

    python examples/flower_sweep/compare.py flower.db [--csv examples/output/flower_sweep.csv]

For every "done" row of the four series (sweep = flower_k, flower_R,
flower_layers, flower_ny) it finds the CSV row of the same series, k, nx,
ny, layers and seed (read from the row's stored config) and compares the
ripples at fmax 1e-3 (``shallow_ripples`` / CSV ``ripples``), the onset
count, the deep count and the fmax 1e-3 energy. It prints the points that
differ and, per series, how many points are in the database and how many
agree, so the flower numbers of docs/results.md can be checked from the database.
"""

from __future__ import annotations

import argparse
import csv
from collections import Counter
from pathlib import Path

from ase.db import connect

HERE = Path(__file__).resolve().parent
SERIES = {"flower_k": "k", "flower_R": "R", "flower_layers": "layers", "flower_ny": "ny"}


def key(series, k, nx, ny, layers, seed):
    return series, round(float(k), 6), int(nx), int(ny), int(layers), int(seed)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("db")
    p.add_argument("--csv", type=Path, default=HERE.parent / "output" / "flower_sweep.csv")
    p.add_argument("--energy-tol", type=float, default=1e-2,
                   help="largest |ΔE| at fmax 1e-3 still counted as the same state")
    a = p.parse_args(argv)
    table = {key(r["series"], r["k"], r["nx"], r["ny"], r["layers"], r["seed"]): r
             for r in csv.DictReader(open(a.csv))}
    seen, same = Counter(), Counter()
    for row in connect(a.db).select(status="done"):
        series = SERIES.get(row.key_value_pairs.get("sweep"))
        if series is None:
            continue
        c = row.data["config"]
        k = key(series, c["metric"]["k"], c["sheet"]["nx"], c["sheet"]["ny"],
                c["sheet"]["layers"], c["relax"]["seed"])
        old = table.get(k)
        seen[series] += 1
        if old is None:
            print(f"{k}: not in the CSV")
            continue
        kv = row.key_value_pairs
        pairs = [("ripples", int(old["ripples"]), kv["shallow_ripples"]),
                 ("onset", int(old["onset_ripples"]), kv.get("onset_ripples")),
                 ("deep", int(old["deep_ripples"]), kv["ripples"])]
        d_e = abs(float(old["energy"]) - kv["shallow_energy"])
        bad = [f"{name} {o} -> {n}" for name, o, n in pairs if o != n]
        if d_e > a.energy_tol:
            bad.append(f"E {float(old['energy']):.5f} -> {kv['shallow_energy']:.5f}")
        if bad:
            print(f"{k}: " + ", ".join(bad))
        else:
            same[series] += 1
    in_csv = Counter(r["series"] for r in table.values())
    for s in SERIES.values():
        print(f"series {s}: {seen[s]} of {in_csv[s]} points in the database, {same[s]} agree "
              f"(ripples, onset, deep count, |ΔE| ≤ {a.energy_tol:g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
