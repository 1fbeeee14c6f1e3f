"""The ``aseleaf`` command.

    aseleaf relax CONFIG.toml --out DIR    relax a sheet; DIR/leaf.traj, leaf.glb, summary.json
    aseleaf relax --resume DIR             continue a stopped run from DIR/checkpoint.npz
    aseleaf info X.traj                    what a trajectory holds, overlaps, self-intersections
    aseleaf shoot --sqrt-g0 4/3 --theta-f pi [--json]   Euler–Lagrange solution (Eq. VAR4)
    aseleaf paper NAME --out DIR [--quick] [--contact]   a figure of the paper by its label (--list)
    aseleaf export X.traj leaf.glb         mesh of a relaxed sheet (GLB, PLY, STL, OBJ)
    aseleaf plot X.traj [--out PNG]        energy and fmax against optimizer step
    aseleaf sweep SWEEP.toml --db TARGET [--workers N] [--scheduler ADDRESS]
                                           relax every point of a sweep on Dask into ase.db
    aseleaf sweep-plot TARGET --x KEY --y KEY [--by KEY] [--where QUERY] [--out PNG]
                                           mean and spread of one key against another

Exit codes: 0 done (a relaxation converged); 2 bad input, in one line on
stderr, never a traceback; 3 a run that diverged (for ``sweep``: a point
that failed, recorded as such); 4 a relaxation that used
its step budget without converging (its results are written, and
``--resume`` with more ``relax.steps`` continues it); 130 stopped by Ctrl-C
or SIGTERM after writing its state.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from .errors import InputError

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_NOT_CONVERGED = 4
EXIT_INTERRUPTED = 130
#: `aseleaf info` finds the Hessian's lowest eigenvalues by default up to this many atoms
INFO_STABILITY_ATOMS = 20_000


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aseleaf: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    """Run the command ``argv``; its exit code. Ctrl-C or SIGTERM at any moment (imports, kernel
    compilation, the start shape, the run) is one line on stderr and exit 130."""
    with _sigterm_interrupts():
        try:
            args = _parser().parse_args(argv)
            return int(args.func(args) or 0)
        except InputError as exc:
            msg = " ".join(str(exc).split()) if "\n" not in str(exc) else str(exc)
            print(f"aseleaf: error: {msg}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:
            print(f"aseleaf: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM outside a relaxation's loop
            print(f"aseleaf: stopped{': ' + str(exc) if str(exc) else ''}", file=sys.stderr)
            return EXIT_INTERRUPTED


@contextlib.contextmanager
def _sigterm_interrupts():
    """SIGTERM raises KeyboardInterrupt("SIGTERM") as Ctrl-C does (in the main thread only);
    a relaxation's loop installs its own handlers for both, which stop it cleanly."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, frame):
        raise KeyboardInterrupt("SIGTERM")

    old = signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _parser() -> _Parser:
    parser = _Parser(prog="aseleaf", description="Shapes of thin sheets with an imposed "
                     "metric (Marder, 'The Shape of the Edge of a Leaf').")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"aseleaf {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("relax", help="relax the sheet of a TOML config")
    p.add_argument("config", nargs="?", help="TOML file with [sheet], [metric], [relax]")
    p.add_argument("--out", help="output folder")
    p.add_argument("--resume", nargs="?", const=True, default=False, metavar="DIR",
                   help="continue the run in DIR (or --out) from its last checkpoint")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results of an earlier run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar or optimizer log")
    p.add_argument("--force", action="store_true",
                   help="run even when the memory estimate exceeds the memory available")
    p.set_defaults(func=cmd_relax)

    p = sub.add_parser("shoot", help="Euler–Lagrange solution of Eq. VAR4 by shooting")
    p.add_argument("--sqrt-g0", required=True, help="L/λ, e.g. 4/3")
    p.add_argument("--theta-f", required=True, help="period in θ, e.g. pi")
    p.add_argument("--C1", default="2", help="bending modulus of Eq. MIN1 (default 2)")
    p.add_argument("--C2", default="3", help="torsion modulus of Eq. MIN1 (default 3)")
    p.add_argument("--guess", help="u4,phidot0,px to start from (default: the analytic solution)")
    p.add_argument("--segments", type=float, default=None,
                   help="multiple-shooting segment length in θ (default: single shooting)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_shoot)

    p = sub.add_parser("paper", help="make a figure of the paper by its label")
    p.add_argument("name", nargs="?", help="figure label (see --list)")
    p.add_argument("--out", help="output folder")
    p.add_argument("--quick", action="store_true", help="small sizes, under a minute")
    p.add_argument("--contact", action="store_true",
                   help="with the self-contact term at its defaults (aseleaf.contact)")
    p.add_argument("--start", help="the figure's start (Membrane_setup: waves or ramp)")
    p.add_argument("--list", action="store_true", help="list the figures")
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("export", help="write a relaxed sheet as a mesh (GLB, PLY, STL, OBJ)")
    p.add_argument("traj")
    p.add_argument("out", help="mesh file; the suffix picks the format")
    p.add_argument("--closed", action="store_true", help="both faces closed into a solid")
    p.add_argument("--color-by", default="energy", help="energy or height (default energy)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("plot", help="energy and fmax against optimizer step")
    p.add_argument("traj")
    p.add_argument("--out", help="PNG or PDF (default: beside the trajectory)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("render", help="a lit 3-D view of a sheet, as the figures draw it")
    p.add_argument("traj")
    p.add_argument("-o", "--out", help="PNG or PDF (default: beside the trajectory, .png)")
    p.add_argument("--frame", type=int, default=-1, help="trajectory frame (default the last)")
    p.add_argument("--color-by", default="height",
                   help="height, energy (per atom), overlaps, or a per-atom array of the frame "
                        "(default height)")
    p.add_argument("--elev", type=float, default=35.0, help="view elevation, degrees")
    p.add_argument("--azim", type=float, default=-60.0, help="view azimuth, degrees")
    p.add_argument("--tiles", type=int, default=1,
                   help="periods of an x-periodic strip drawn side by side")
    p.add_argument("--zoom", type=float, default=1.0, help="scale of the box in the figure")
    p.add_argument("--title", help="title above the view")
    p.add_argument("--dpi", type=int, default=150)
    p.set_defaults(func=cmd_render)

    _add_sweep(sub)

    p = sub.add_parser("info", help="describe an aseleaf trajectory")
    p.add_argument("traj")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--stability", action=argparse.BooleanOptionalAction, default=None,
                   help="minimum or saddle: the lowest eigenvalues of the Hessian (default: on "
                        f"for sheets up to {INFO_STABILITY_ATOMS} atoms)")
    p.set_defaults(func=cmd_info)

    return parser


RELAX_FILES = ("leaf.traj", "summary.json", "checkpoint.npz", "relax.log")


def cmd_relax(args) -> int:
    """Relax a config's sheet into --out, checkpointing; --resume continues a stopped run."""
    out = _relax_out(args)
    paths = {name: out / name for name in RELAX_FILES}
    cfg = _resumed_config(args, paths) if args.resume else _new_config(args, paths)
    from .memory import check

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
    from .contact import overlaps
    from .io import write_json_atomic
    from .mesh import export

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
    from . import checkpoint as ck
    from .config import load_config, parse_config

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
    from .config import load_config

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
    """Relax ``atoms`` as ``cfg`` says, [relax] then each [[stage]]; (summary, exit code).

    Stage k ≥ 1 writes ``leaf.stageK.traj`` and ``checkpoint.stageK.npz``; on
    ``--resume`` a finished stage resumes to its end at once and the stopped
    one continues step for step. The summary is the last stage's, with
    ``stage`` its number and, with stages, ``stages`` one record a stage.
    """
    from .errors import RelaxDiverged
    from .relax import relax

    r, out, done = cfg.relax, paths["leaf.traj"].parent, []
    meta = {"config": _without_steps(cfg.todict())}
    for k, st in enumerate([r, *cfg.stages]):
        traj, ckpt = ((paths["leaf.traj"], paths["checkpoint.npz"]) if k == 0 else
                      (out / f"leaf.stage{k}.traj", out / f"checkpoint.stage{k}.npz"))
        start = ({"initial": r["initial"], "seed": r["seed"], "noise": r["noise"],
                  "start_options": cfg.start} if k == 0 else {"initial": "current"})
        try:
            result = relax(atoms, fmax=st["fmax"], steps=st["steps"], optimizer=st["optimizer"],
                           trajectory=traj, logfile=None if args.quiet else paths["relax.log"],
                           free_period=r["free_period"], maxstep=st["maxstep"],
                           traj_interval=st["traj_interval"],
                           progress=False if args.quiet else None, checkpoint=ckpt,
                           checkpoint_interval=r["checkpoint_interval"],
                           checkpoint_seconds=r["checkpoint_seconds"],
                           resume=bool(args.resume) and (k == 0 or ckpt.exists()),
                           meta=meta if k == 0 else {**meta, "stage": k}, **start)
        except RelaxDiverged as exc:
            print(f"aseleaf: {exc}", file=sys.stderr)
            return {"energy": float(atoms.get_potential_energy()), "converged": False,
                    "diverged": str(exc), "steps": int(atoms.info.get("step", 0)),
                    **({"stage": k, "stages": done} if cfg.stages else {})}, EXIT_DIVERGED
        done.append({"stage": k, "name": st.get("name"), **result.todict()})
        if result.interrupted:
            break
    code = (EXIT_INTERRUPTED if result.interrupted else 0 if result.converged
            else EXIT_NOT_CONVERGED)
    summary = result.todict()
    if cfg.stages:
        summary.update(stage=len(done) - 1, stages=done)
    return summary, code


def _without_steps(cfg: dict) -> dict:
    relax = {k: v for k, v in cfg["relax"].items() if k != "steps"}
    return {**cfg, "relax": relax}


def _config_changes(saved: dict, now: dict):
    from .relax import diff

    yield from diff(_without_steps(saved), _without_steps(now))


def _number(text: str, name: str) -> float:
    """A number from text like ``4/3`` or ``pi``, through the safe expression parser."""
    import math

    import numpy as np

    from .metric import MetricError, compile_expression

    try:
        value = float(compile_expression(text)(np.array(0.0), np.array(0.0)))
    except MetricError as exc:
        raise InputError(f"{name} = {text!r} is not a number: {exc}") from None
    if not math.isfinite(value):
        raise InputError(f"{name} = {text!r} is not a finite number")
    return value


def cmd_shoot(args) -> int:
    from . import elastica

    sqrt_g0 = _number(args.sqrt_g0, "--sqrt-g0")
    theta_f = _number(args.theta_f, "--theta-f")
    C1, C2 = _number(args.C1, "--C1"), _number(args.C2, "--C2")
    guess = None
    if args.guess:
        parts = args.guess.split(",")
        if len(parts) != 3:
            raise InputError(f"--guess takes u4,phidot0,px (three numbers), got {args.guess!r}")
        guess = tuple(_number(t, "--guess") for t in parts)
    try:
        sol = elastica.shoot(sqrt_g0=sqrt_g0, theta_f=theta_f, C1=C1, C2=C2, guess=guess,
                             **({} if args.segments is None else
                                {"segment_length": args.segments}))
    except elastica.ShootingError as exc:
        print(f"aseleaf: shooting failed: {exc}", file=sys.stderr)
        return EXIT_DIVERGED
    except ValueError as exc:
        raise InputError(str(exc)) from None
    d = sol.todict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        print(f"u4(0) = {d['u4']:.6f}  phidot(0) = {d['phidot0']:.6f}  px = {d['px']:.6f}  "
              f"theta_f = {d['theta_f']:.6f}  sqrt_g0 = {d['sqrt_g0']:.6f}  "
              f"E = {d['energy']:.6f} K a^3 (L = 200, R = 200/pi)")
    return 0


def cmd_paper(args) -> int:
    from . import paper

    if args.list or not args.name:
        for name, (_, what) in paper.FIGURES.items():
            print(f"{name:<18} {what}")
        return 0
    if not args.out:
        raise InputError("aseleaf paper NAME needs --out DIR")
    summary = paper.make(args.name, args.out, quick=args.quick,
                         contact=True if args.contact else None, start=args.start)
    from .io import write_json_atomic

    # not NAME.json: a resumable figure keeps its run state there (Membrane_setup.json)
    write_json_atomic(Path(args.out) / f"{args.name}_summary.json", summary)
    if summary.get("headline"):
        print(f"{args.name}: {summary['headline']}")
    for f in summary.get("files", []):
        print(f)
    return 0


def cmd_export(args) -> int:
    from . import mesh

    path = mesh.export(args.traj, args.out, closed=args.closed, color_by=args.color_by)
    print(path)
    return 0


def cmd_plot(args) -> int:
    from . import plots
    from .io import load

    load(args.traj, 0)  # not aseleaf's (e.g. an EMT run): the same refusal as info and export
    out = args.out or str(Path(args.traj).with_suffix(".png"))
    print(plots.convergence(args.traj, out))
    return 0


def cmd_render(args) -> int:
    from . import plots
    from .io import load

    out = plots.check_suffix(args.out or Path(args.traj).with_suffix(".png"))
    if args.tiles < 1 or not args.zoom > 0 or args.dpi < 1:
        raise InputError(f"--tiles and --dpi must be ≥ 1 and --zoom > 0, got {args.tiles}, "
                         f"{args.dpi}, {args.zoom}")
    atoms = load(args.traj, args.frame)
    if args.tiles > 1 and not (atoms.pbc[0] and atoms.calc.lattice.spec.geometry == "strip"):
        raise InputError(f"--tiles {args.tiles} needs an x-periodic strip")
    print(plots.render_sheet(atoms, out, color_by=args.color_by, elev=args.elev,
                             azim=args.azim, tiles=args.tiles, zoom=args.zoom,
                             title=args.title, dpi=args.dpi))
    return 0


def _add_sweep(sub) -> None:
    p = sub.add_parser("sweep", help="relax every point of a sweep file on Dask, into ase.db")
    p.add_argument("config", help="TOML relax config with a [sweep] table (grid, zip)")
    p.add_argument("--db", required=True, metavar="TARGET",
                   help="results.db (SQLite) or postgresql://user@host:port/dbname")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the number of cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask cluster, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--quiet", action="store_true", help="no progress bar or lines")
    p.add_argument("--force", action="store_true",
                   help="run even a point whose memory estimate exceeds the memory available")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-plot", help="one key of a sweep's rows against another")
    p.add_argument("db", metavar="TARGET", help="the --db of aseleaf sweep")
    p.add_argument("--x", required=True, help="key on the x axis, e.g. metric_k or bound")
    p.add_argument("--y", required=True, help="key on the y axis, e.g. ripples or energy")
    p.add_argument("--by", help="one line per value of this key, e.g. sheet_layers")
    p.add_argument("--where", help="ase db query selecting rows, e.g. sweep=flower_k")
    p.add_argument("--out", help="PNG or PDF (default: beside a SQLite TARGET, or here)")
    p.set_defaults(func=cmd_sweep_plot)


def cmd_sweep(args) -> int:
    """Validate every point, then run those not done yet; exit 3 if any point failed."""
    from .sweep.run import run_sweep
    from .sweep.spec import load_sweep

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: give at least 1")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers starts a local cluster; with --scheduler the cluster's "
                         "own workers run the points: give one of them")
    sweep = load_sweep(args.config, force=args.force)
    print(f"aseleaf sweep {sweep.name}: {len(sweep.points)} points over "
          f"{', '.join(sweep.keys)} -> {args.db}", file=sys.stderr, flush=True)
    report = run_sweep(sweep, args.db, workers=args.workers, scheduler=args.scheduler,
                       progress=False if args.quiet else None)
    for line in report.errors:
        print(f"aseleaf: failed: {line}", file=sys.stderr)
    print(f"{sweep.name}: {report.total} points, {report.skipped} already done, "
          f"{report.done} done now, {report.failed} failed, {report.wall_s:.1f} s -> {args.db}")
    return EXIT_DIVERGED if report.failed else 0


def cmd_sweep_plot(args) -> int:
    from . import plots
    from .sweep import db as sweep_db

    db = sweep_db.connect(args.db, must_exist=True)
    table = sweep_db.aggregate(sweep_db.rows(db, args.where), args.x, args.y, args.by)
    print(f"# {args.y}: mean ± sample std [min, max] over the n rows of each point")
    for r in table:
        print(("" if args.by is None else f"{args.by}={_short(r['by'])}  ")
              + f"{args.x}={_short(r['x'])}  {args.y} {r['mean']:.4g} ± {r['std']:.2g} "
              f"[{r['min']:.4g}, {r['max']:.4g}] n={r['n']}")
    out = args.out
    if out is None:
        stem = "sweep" if sweep_db.is_postgres(args.db) else Path(args.db).stem
        base = Path(".") if sweep_db.is_postgres(args.db) else Path(args.db).parent
        out = base / f"{stem}_{args.y}_vs_{args.x}.png"
    print(plots.sweep(table, out, x=args.x, y=args.y, by=args.by))
    return 0


def _short(v):
    return f"{v:.6g}" if isinstance(v, float) else v


def cmd_info(args) -> int:
    from .calculator import fmax
    from .io import load, read_frames
    from .mesh import contact_report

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
        "fmax": fmax(forces),
    }
    # contact, overlaps (atoms within 0.5 a of sheet 4 a away at rest), self_intersections
    # (crossing pairs of mid-surface triangles) and self_intersections_far (> 4 a apart at rest)
    info.update({k: v for k, v in contact_report(atoms).items() if not k.startswith("energy")})
    if args.stability or (args.stability is None and len(atoms) <= INFO_STABILITY_ATOMS):
        from .stability import stability

        st = stability(atoms, k=3)
        info.update({"stability": "minimum" if st.minimum else "saddle",
                     "lambda_min": st.lowest, "lowest_eigenvalues": st.eigenvalues.tolist(),
                     "lowest_mode": st.lowest_mode(atoms)})
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        for k, v in info.items():
            print(f"{k:>9}: {v}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
