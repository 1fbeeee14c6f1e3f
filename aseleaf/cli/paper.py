"""``aseleaf paper``: a figure of the paper by its LaTeX label"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

NAME = "paper"
HELP = "make a figure of the paper by its label"


def add_arguments(parser) -> None:
    """Declare ``aseleaf paper``'s arguments: the figure label, ``--out``, ``--quick``,
    ``--contact``, ``--start``, ``--list``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("name", nargs="?", help="figure label (see --list)")
    parser.add_argument("--out", help="output folder")
    parser.add_argument("--quick", action="store_true", help="small sizes, under a minute")
    parser.add_argument("--contact", action="store_true",
                        help="with the self-contact term at its defaults (aseleaf.contact)")
    parser.add_argument("--start", help="the figure's start (Membrane_setup: waves or ramp)")
    parser.add_argument("--list", action="store_true", help="list the figures")


def run(args) -> int:
    """Make a figure of the paper (:func:`aseleaf.paper.make`) into ``--out``, writing
    NAME_summary.json there and printing its headline and files; with ``--list`` or no
    name, list the figures.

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
        If a name is given without ``--out``, or the name is unknown.
    """
    from .. import paper

    if args.list or not args.name:
        for name, (_, what) in paper.FIGURES.items():
            print(f"{name:<18} {what}")
        return 0
    if not args.out:
        raise InputError("aseleaf paper NAME needs --out DIR")
    summary = paper.make(args.name, args.out, quick=args.quick,
                         contact=True if args.contact else None, start=args.start)
    from ..io import write_json_atomic

    # not NAME.json: a resumable figure keeps its run state there (Membrane_setup.json)
    write_json_atomic(Path(args.out) / f"{args.name}_summary.json", summary)
    if summary.get("headline"):
        print(f"{args.name}: {summary['headline']}")
    for f in summary.get("files", []):
        print(f)
    return 0
