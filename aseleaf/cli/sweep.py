"""``aseleaf sweep``: relax every point of a sweep file on Dask, into ase.db"""

from __future__ import annotations

import sys

from ..errors import InputError
from .exits import EXIT_DIVERGED

NAME = "sweep"
HELP = "relax every point of a sweep file on Dask, into ase.db"


def add_arguments(parser) -> None:
    """Declare ``aseleaf sweep``'s arguments: the sweep config, ``--db``, ``--workers``,
    ``--scheduler``, ``--checkpoints``, ``--remeasure``, ``--quiet``, ``--force``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("config", help="TOML relax config with a [sweep] table (grid, zip)")
    parser.add_argument("--db", required=True, metavar="TARGET",
                        help="results.db (SQLite) or postgresql://user@host:port/dbname")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="an existing Dask cluster, e.g. tcp://127.0.0.1:8786")
    parser.add_argument("--checkpoints", metavar="DIR", default=None,
                        help="where the points in flight checkpoint, so that a stopped sweep "
                             "resumes them (default: next to a SQLite --db, results.db -> "
                             "results.points/; none for PostgreSQL or --scheduler)")
    parser.add_argument("--remeasure", action="store_true",
                        help="relax nothing: measure the done rows again from their stored "
                             "states with this version's measures (lambda_min kept)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or lines")
    parser.add_argument("--force", action="store_true",
                        help="run even a point whose memory estimate exceeds the memory available")


def run(args) -> int:
    """Validate every point, then run those not done yet; exit 3 if any point failed.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments :func:`add_arguments` declares, parsed.

    Returns
    -------
    int
        0, or :data:`~aseleaf.cli.EXIT_DIVERGED` (3) if any point failed.

    Raises
    ------
    aseleaf.errors.InputError
        If ``--workers`` < 1, both ``--workers`` and ``--scheduler`` are given, or
        the sweep file is bad.
    """
    from ..sweep.run import run_sweep
    from ..sweep.spec import load_sweep

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: give at least 1")
    if args.workers is not None and args.scheduler:
        raise InputError("--workers starts a local cluster; with --scheduler the cluster's "
                         "own workers run the points: give one of them")
    sweep = load_sweep(args.config, force=args.force)
    if args.remeasure:
        from ..sweep.run import remeasure

        n = remeasure(sweep, args.db, progress=not args.quiet)
        print(f"{sweep.name}: {n} of {len(sweep.points)} points measured again -> {args.db}")
        return 0
    print(f"aseleaf sweep {sweep.name}: {len(sweep.points)} points over "
          f"{', '.join(sweep.keys)} -> {args.db}", file=sys.stderr, flush=True)
    report = run_sweep(sweep, args.db, workers=args.workers, scheduler=args.scheduler,
                       progress=False if args.quiet else None,
                       checkpoints=args.checkpoints or True)
    for line in report.errors:
        print(f"aseleaf: failed: {line}", file=sys.stderr)
    print(f"{sweep.name}: {report.total} points, {report.skipped} already done, "
          f"{report.done} done now, {report.failed} failed, {report.wall_s:.1f} s -> {args.db}")
    return EXIT_DIVERGED if report.failed else 0
