"""``aseleaf plot``: energy and fmax against optimizer step"""

from __future__ import annotations

from pathlib import Path

NAME = "plot"
HELP = "energy and fmax against optimizer step"


def add_arguments(parser) -> None:
    """Declare ``aseleaf plot``'s arguments: the trajectory and ``--out``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("traj")
    parser.add_argument("--out", help="PNG or PDF (default: beside the trajectory)")


def run(args) -> int:
    """Plot energy and fmax against optimizer step (:func:`aseleaf.plots.convergence`),
    by default to the trajectory's name with .png; print the file written.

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
        If the file is not an aseleaf trajectory.
    """
    from .. import plots
    from ..io import load

    load(args.traj, 0)  # not aseleaf's (e.g. an EMT run): the same refusal as info and export
    out = args.out or str(Path(args.traj).with_suffix(".png"))
    print(plots.convergence(args.traj, out))
    return 0
