"""The ``aseleaf`` command.

    aseleaf relax CONFIG.toml --out DIR    relax a sheet; DIR/leaf.traj, DIR/summary.json
    aseleaf relax --resume --out DIR       continue a stopped run from DIR/checkpoint.npz
    aseleaf info X.traj                    what a trajectory holds

Bad input ends in one line on stderr and exit code 2, never a traceback; a
run that diverges exits 3; one stopped by Ctrl-C or SIGTERM exits 130 after
writing its state.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import InputError

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aseleaf: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="aseleaf", description="Shapes of thin sheets with an imposed "
                     "metric (Marder, 'The Shape of the Edge of a Leaf').")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("relax", help="relax the sheet of a TOML config")
    p.add_argument("config", nargs="?", help="TOML file with [sheet], [metric], [relax]")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out from its last checkpoint")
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
    """Relax a config's sheet into --out, checkpointing; --resume continues a stopped run."""
    from . import checkpoint as ck
    from .config import load_config, parse_config
    from .io import write_json_atomic
    from .relax import RelaxDiverged, relax

    out = Path(args.out)
    paths = {name: out / name for name in ("leaf.traj", "summary.json", "checkpoint.npz",
                                           "relax.log")}
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a folder")
    if args.resume:
        saved = ck.load(paths["checkpoint.npz"])
        saved_cfg = saved["meta"]["user"]["config"]
        if args.config:
            cfg = load_config(args.config)
        else:
            relax_cfg = {**saved_cfg["relax"], "steps": saved["target_steps"]}
            cfg = parse_config({**saved_cfg, "relax": relax_cfg})
        changed = [f"{k}: {a!r} -> {b!r}" for k, a, b in _config_changes(saved_cfg, cfg.todict())]
        if changed:
            raise InputError(f"cannot resume {str(out)!r}: the config changed "
                             f"({'; '.join(changed)}); only relax.steps may change")
    else:
        if args.config is None:
            raise InputError("give a CONFIG.toml (or --resume to continue a run in --out)")
        cfg = load_config(args.config)
        existing = [n for n in ("leaf.traj", "summary.json", "checkpoint.npz")
                    if paths[n].exists()]
        if existing and not args.overwrite:
            raise InputError(f"{str(out)!r} already holds {', '.join(existing)} from an earlier "
                             "run; pass --resume to continue it, --overwrite to replace it, or "
                             "choose another --out")
    atoms = cfg.build()
    r = dict(cfg.relax)
    out.mkdir(parents=True, exist_ok=True)
    if not args.resume:
        for n in ("summary.json", "checkpoint.npz"):
            paths[n].unlink(missing_ok=True)
    summary: dict = {}
    code = 0
    try:
        result = relax(atoms, fmax=r["fmax"], steps=r["steps"], optimizer=r["optimizer"],
                       trajectory=paths["leaf.traj"],
                       logfile=None if args.quiet else paths["relax.log"],
                       free_period=r["free_period"], initial=r["initial"], seed=r["seed"],
                       noise=r["noise"], maxstep=r["maxstep"], traj_interval=r["traj_interval"],
                       progress=False if args.quiet else None,
                       checkpoint=paths["checkpoint.npz"],
                       checkpoint_interval=r["checkpoint_interval"],
                       checkpoint_seconds=r["checkpoint_seconds"], resume=args.resume,
                       meta={"config": _without_steps(cfg.todict())})
        summary = result.todict()
        if result.interrupted:
            code = EXIT_INTERRUPTED
    except RelaxDiverged as exc:
        print(f"aseleaf: {exc}", file=sys.stderr)
        summary = {"energy": float(atoms.get_potential_energy()), "converged": False,
                   "diverged": str(exc), "steps": int(atoms.info.get("step", 0))}
        code = EXIT_DIVERGED
    summary.update({"energy_unit": "K a^3", "config": cfg.todict(),
                    "n_atoms": len(atoms), "n_bonds": atoms.calc.lattice.n_bonds,
                    "period": float(atoms.cell[0, 0]) if atoms.pbc[0] else None})
    if args.config:
        summary["config_file"] = str(Path(args.config).resolve())
    write_json_atomic(paths["summary.json"], summary)
    print(f"energy {summary['energy']:.6f} K a^3  fmax {summary.get('fmax', float('nan')):.2e}  "
          f"steps {summary.get('steps', '?')}  converged {summary['converged']}"
          + ("  interrupted" if summary.get("interrupted") else "")
          + (f"  wall {summary['wall_s']:.1f} s" if "wall_s" in summary else "")
          + f"  -> {paths['leaf.traj']}")
    return code


def _without_steps(cfg: dict) -> dict:
    relax = {k: v for k, v in cfg["relax"].items() if k != "steps"}
    return {**cfg, "relax": relax}


def _config_changes(saved: dict, now: dict):
    from .relax import _diff

    yield from _diff(_without_steps(saved), _without_steps(now))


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
