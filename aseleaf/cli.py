"""The ``aseleaf`` command.

    aseleaf relax CONFIG.toml --out DIR    relax a sheet; DIR/leaf.traj, DIR/summary.json
    aseleaf info X.traj                    what a trajectory holds

Bad input ends in one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from .errors import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aseleaf: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="aseleaf", description="Shapes of thin sheets with an imposed "
                     "metric (Marder, 'The Shape of the Edge of a Leaf').")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("relax", help="relax the sheet of a TOML config")
    p.add_argument("config", help="TOML file with [sheet], [metric], [relax]")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results of an earlier run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar or optimizer log")
    p.set_defaults(func=cmd_relax)

    p = sub.add_parser("info", help="describe an aseleaf trajectory")
    p.add_argument("traj")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_info)

    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        msg = " ".join(str(exc).split()) if "\n" not in str(exc) else str(exc)
        print(f"aseleaf: error: {msg}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        print(f"aseleaf: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return EXIT_BAD_INPUT


def cmd_relax(args) -> int:
    from .config import load_config
    from .io import write_json_atomic
    from .relax import relax

    cfg = load_config(args.config)
    out = Path(args.out)
    traj_path, summary_path = out / "leaf.traj", out / "summary.json"
    existing = [p.name for p in (traj_path, summary_path) if p.exists()]
    if existing and not args.overwrite:
        raise InputError(f"{str(out)!r} already holds {', '.join(existing)} from an earlier run; "
                         "pass --overwrite or choose another --out")
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a folder")
    atoms = cfg.build()
    r = dict(cfg.relax)
    out.mkdir(parents=True, exist_ok=True)
    part = out / ".leaf.traj.part"
    interrupted = False
    t0 = time.perf_counter()
    try:
        result = relax(atoms, fmax=r["fmax"], steps=r["steps"], optimizer=r["optimizer"],
                       trajectory=part, logfile=None if args.quiet else out / "relax.log",
                       free_period=r["free_period"], initial=r["initial"], seed=r["seed"],
                       noise=r["noise"], maxstep=r["maxstep"], traj_interval=r["traj_interval"],
                       progress=None if not args.quiet else False)
        summary = result.todict()
    except KeyboardInterrupt:
        interrupted = True
        from .io import load

        last = load(part)
        summary = {"energy": float(last.get_potential_energy()), "converged": False,
                   "interrupted": True, "wall_s": time.perf_counter() - t0}
    os.replace(part, traj_path)
    summary.update({"energy_unit": "K a^3", "config": cfg.todict(),
                    "config_file": str(Path(args.config).resolve())})
    if "n_atoms" not in summary:
        summary.update(n_atoms=len(atoms), n_bonds=atoms.calc.lattice.n_bonds)
    write_json_atomic(summary_path, summary)
    print(f"energy {summary['energy']:.6f} K a^3  fmax {summary.get('fmax', float('nan')):.2e}  "
          f"steps {summary.get('steps', '?')}  converged {summary['converged']}  "
          f"wall {summary['wall_s']:.1f} s  -> {traj_path}")
    return EXIT_INTERRUPTED if interrupted else 0


def cmd_info(args) -> int:
    import numpy as np

    from .io import load, read_frames

    atoms = load(args.traj)
    _, n_frames = read_frames(args.traj, 0)
    calc = atoms.calc
    forces = atoms.get_forces()
    info = {
        "file": str(args.traj),
        "frames": n_frames,
        "n_atoms": len(atoms),
        "n_bonds": calc.lattice.n_bonds,
        "sheet": calc.parameters["sheet"],
        "metric": calc.parameters["metric"],
        "K": calc.parameters["K"],
        "period": float(atoms.cell[0, 0]) if atoms.pbc[0] else None,
        "energy": float(atoms.get_potential_energy()),
        "fmax": float(np.sqrt((forces**2).sum(axis=1)).max()),
    }
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k:>9}: {v}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
