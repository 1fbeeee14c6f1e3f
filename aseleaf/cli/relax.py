"""``aseleaf relax``: relax the sheet of a TOML config into a run folder, or resume one"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from ..errors import InputError
from .exits import EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_NOT_CONVERGED

NAME = "relax"
HELP = "relax the sheet of a TOML config"
RELAX_FILES = ("leaf.traj", "summary.json", "checkpoint.npz", "relax.log")


def add_arguments(parser) -> None:
    """Declare ``aseleaf relax``'s arguments: the config, ``--out``, ``--resume``,
    ``--overwrite``, ``--quiet``, ``--force``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("config", nargs="?", help="TOML file with [sheet], [metric], [relax]")
    parser.add_argument("--out", help="output folder")
    parser.add_argument("--resume", nargs="?", const=True, default=False, metavar="DIR",
                        help="continue the run in DIR (or --out) from its last checkpoint")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the results of an earlier run in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or optimizer log")
    parser.add_argument("--force", action="store_true",
                        help="run even when the memory estimate exceeds the memory available")


def run(args) -> int:
    """Relax a config's sheet into --out, checkpointing; --resume continues a stopped run.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments :func:`add_arguments` declares, parsed.

    Returns
    -------
    int
        0 converged, :data:`~aseleaf.cli.EXIT_NOT_CONVERGED` (4),
        :data:`~aseleaf.cli.EXIT_DIVERGED` (3) or :data:`~aseleaf.cli.EXIT_INTERRUPTED`
        (130); the summary.json written says which.

    Raises
    ------
    aseleaf.errors.InputError
        If the folders, the config or a resumed run's config are not right, or the
        memory estimate is too large without ``--force``.
    """
    out = _relax_out(args)
    paths = {name: out / name for name in RELAX_FILES}
    cfg = _resumed_config(args, paths) if args.resume else _new_config(args, paths)
    from ..memory import check

    check(cfg, force=args.force)  # before the sheet is allocated
    atoms = cfg.build()
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    if not args.resume:
        for n in ("summary.json", "checkpoint.npz"):
            paths[n].unlink(missing_ok=True)
        for f in out.glob("checkpoint.stage*.npz"):
            f.unlink()
    _announce(cfg, atoms, paths, args)
    try:
        summary, code = _run_relax(cfg, atoms, paths, args)
    except BaseException:  # refused or stopped before the run wrote its state
        if created and not any(paths[n].exists() for n in ("leaf.traj", "checkpoint.npz")):
            paths["relax.log"].unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                out.rmdir()
        raise
    summary["status"] = {0: "converged", EXIT_NOT_CONVERGED: "not converged",
                         EXIT_DIVERGED: "diverged", EXIT_INTERRUPTED: "interrupted"}[code]
    summary.update({"energy_unit": "K a^3", "config": cfg.todict(),
                    "n_atoms": len(atoms), "n_bonds": atoms.calc.lattice.n_bonds,
                    "period": float(atoms.cell[0, 0]) if atoms.pbc[0] else None})
    if args.config:
        summary["config_file"] = str(Path(args.config).resolve())
    from ..contact import overlaps
    from ..io import write_json_atomic
    from ..mesh import export

    summary["overlaps"] = overlaps(atoms)
    summary["mesh"] = str(export(atoms, out / "leaf.glb"))
    write_json_atomic(paths["summary.json"], summary)
    last = ([cfg.relax, *cfg.stages])[summary.get("stage", 0)]
    print(f"{summary['status']}: energy {summary['energy']:.10f} K a^3  "
          f"fmax {summary.get('fmax', float('nan')):.2e} (target {last['fmax']:g})  "
          + (f"stage {summary['stage']} of {len(cfg.stages)}: " if cfg.stages else "")
          + f"steps {summary.get('steps', '?')} of {last['steps']}"
          + (f"  wall {summary['wall_s']:.1f} s" if "wall_s" in summary else "")
          + f"  -> {paths['leaf.traj']}")
    return code


def _announce(cfg, atoms, paths: dict[str, Path], args) -> None:
    """One start-up line on stderr, terminal or not: what runs, how far, where it writes."""
    s, r = cfg.sheet, cfg.relax
    shape = f"{s['nx']}×{s['ny']}×{s['layers']} {s['geometry']}" + (
        f", period {s['period']:g}" if s.get("period") is not None else "")
    start = "resumed from its checkpoint" if args.resume else f"start {r['initial']}"
    log = "no log" if args.quiet else f"log {paths['relax.log']}"
    then = "".join(f", then {st['optimizer']} to {st['fmax']:g} in {st['steps']}"
                   for st in cfg.stages)
    print(f"aseleaf relax: {len(atoms)} atoms ({shape}), {start}, {r['optimizer']} to fmax "
          f"{r['fmax']:g} in at most {r['steps']} steps{then}; {log}, trajectory "
          f"{paths['leaf.traj']}", file=sys.stderr, flush=True)


def _relax_out(args) -> Path:
    """The run folder: --out, or the folder given to --resume."""
    folder = args.resume if isinstance(args.resume, str) else None
    if folder is not None and args.out is not None and Path(folder) != Path(args.out):
        raise InputError(f"--resume {folder!r} and --out {args.out!r} name two folders; give "
                         "one (aseleaf relax --resume DIR)")
    out = folder or args.out
    if out is None:
        raise InputError("give --out DIR (or --resume DIR to continue the run in DIR)")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"run folder {str(out)!r} exists and is not a folder")
    return out


def _resumed_config(args, paths: dict[str, Path]):
    """The config of the run to resume; refused if CONFIG changed more than relax.steps."""
    from .. import checkpoint as ck
    from ..config import load_config, parse_config

    saved = ck.load(paths["checkpoint.npz"])
    saved_cfg = saved["meta"]["user"]["config"]
    if args.config:  # files=False: the run's start (relax.initial) is not read again
        cfg = load_config(args.config, files=False)
    else:
        relax_cfg = {**saved_cfg["relax"], "steps": saved["target_steps"]}
        cfg = parse_config({**saved_cfg, "relax": relax_cfg}, files=False)
    changed = [f"{k}: {a!r} -> {b!r}" for k, a, b in _config_changes(saved_cfg, cfg.todict())]
    if changed:
        raise InputError(f"cannot resume {str(paths['checkpoint.npz'].parent)!r}: the config "
                         f"changed ({'; '.join(changed)}); only relax.steps may change")
    return cfg


def _new_config(args, paths: dict[str, Path]):
    from ..config import load_config

    if args.config is None:
        raise InputError("give a CONFIG.toml (or --resume DIR to continue a run)")
    cfg = load_config(args.config)
    existing = [n for n in ("leaf.traj", "summary.json", "checkpoint.npz") if paths[n].exists()]
    if existing and not args.overwrite:
        raise InputError(f"{str(paths['leaf.traj'].parent)!r} already holds "
                         f"{', '.join(existing)} from an earlier run; pass --resume to continue "
                         "it, --overwrite to replace it, or choose another --out")
    return cfg


def _run_relax(cfg, atoms, paths: dict[str, Path], args) -> tuple[dict, int]:
    """Relax ``atoms`` as ``cfg`` says, [relax] then each [[stage]] (:func:`aseleaf.stages.
    run_stages`, into the run folder); (summary, exit code). The summary is the last
    stage's, with ``stage`` its number and, with stages, ``stages`` one record a stage.
    """
    from ..errors import RelaxDiverged
    from ..stages import run_stages

    try:
        run = run_stages(atoms, cfg, paths["leaf.traj"].parent, resume=bool(args.resume),
                         logfile=None if args.quiet else paths["relax.log"],
                         progress=False if args.quiet else None)
    except RelaxDiverged as exc:
        print(f"aseleaf: {exc}", file=sys.stderr)
        return {"energy": float(atoms.get_potential_energy()), "converged": False,
                "diverged": str(exc), "steps": int(atoms.info.get("step", 0)),
                **({"stage": exc.stage, "stages": exc.stages} if cfg.stages else {})
                }, EXIT_DIVERGED
    result = run.result
    code = (EXIT_INTERRUPTED if result.interrupted else 0 if result.converged
            else EXIT_NOT_CONVERGED)
    summary = result.todict()
    if cfg.stages:
        summary.update(stage=len(run.stages) - 1, stages=run.stages)
    return summary, code


def _config_changes(saved: dict, now: dict):
    from ..relax import diff
    from ..stages import without_steps

    yield from diff(without_steps(saved), without_steps(now))
