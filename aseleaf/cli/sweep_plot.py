"""``aseleaf sweep-plot``: one key of a sweep's rows against another"""

from __future__ import annotations

from pathlib import Path

NAME = "sweep-plot"
HELP = "one key of a sweep's rows against another"


def add_arguments(parser) -> None:
    """Declare ``aseleaf sweep-plot``'s arguments: the database, ``--x``, ``--y``,
    ``--by``, ``--where``, ``--lowest``, ``--log``, ``--out``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("db", metavar="TARGET", help="the --db of aseleaf sweep")
    parser.add_argument("--x", required=True, help="key on the x axis, e.g. metric_k or bound")
    parser.add_argument("--y", required=True, help="key on the y axis, e.g. ripples or energy")
    parser.add_argument("--by", help="one line per value of this key, e.g. sheet_layers")
    parser.add_argument("--where", help="ase db query selecting rows, e.g. sweep=flower_k")
    parser.add_argument("--lowest", metavar="KEY",
                        help="per point, the y of the row of lowest KEY (e.g. energy: the "
                             "lowest of several starts) instead of the mean over the rows")
    parser.add_argument("--log", action="store_true", help="logarithmic x and y axes")
    parser.add_argument("--out", help="PNG or PDF (default: beside a SQLite TARGET, or here)")


def run(args) -> int:
    """Print one key of a sweep's rows against another, aggregated per point (mean ±
    std [min, max], or the row of lowest ``--lowest``), and plot it
    (:func:`aseleaf.plots.sweep`); print the file written.

    Parameters
    ----------
    args : argparse.Namespace
        The arguments :func:`add_arguments` declares, parsed.

    Returns
    -------
    int
        0.

    Raises
    ------
    aseleaf.errors.InputError
        If the database does not exist or cannot be reached, or a key or the
        query is not valid.
    """
    from .. import plots
    from ..sweep import db as sweep_db

    db = sweep_db.connect(args.db, must_exist=True)
    table = sweep_db.aggregate(sweep_db.rows(db, args.where), args.x, args.y, args.by,
                               lowest=args.lowest)
    if args.lowest:
        print(f"# {args.y} of the row of lowest {args.lowest} among the n rows of each point")
    else:
        print(f"# {args.y}: mean ± sample std [min, max] over the n rows of each point")
    for r in table:
        what = (f"{r['mean']:.6g}" if args.lowest else
                f"{r['mean']:.4g} ± {r['std']:.2g} [{r['min']:.4g}, {r['max']:.4g}]")
        print(("" if args.by is None else f"{args.by}={_short(r['by'])}  ")
              + f"{args.x}={_short(r['x'])}  {args.y} {what} n={r['n']}")
    out = args.out
    if out is None:
        stem = "sweep" if sweep_db.is_postgres(args.db) else Path(args.db).stem
        base = Path(".") if sweep_db.is_postgres(args.db) else Path(args.db).parent
        out = base / f"{stem}_{args.y}_vs_{args.x}.png"
    print(plots.sweep(table, out, x=args.x, y=args.y, by=args.by, log=args.log,
                      lowest=args.lowest))
    return 0


def _short(v):
    return f"{v:.6g}" if isinstance(v, float) else v
