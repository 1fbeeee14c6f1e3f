"""``aseleaf export``: a relaxed sheet as a mesh (GLB, PLY, STL, OBJ)"""

from __future__ import annotations

NAME = "export"
HELP = "write a relaxed sheet as a mesh (GLB, PLY, STL, OBJ)"


def add_arguments(parser) -> None:
    """Declare ``aseleaf export``'s arguments: the trajectory, the mesh file, ``--closed``,
    ``--color-by``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("traj")
    parser.add_argument("out", help="mesh file; the suffix picks the format")
    parser.add_argument("--closed", action="store_true", help="both faces closed into a solid")
    parser.add_argument("--color-by", default="energy", help="energy or height (default energy)")


def run(args) -> int:
    """Write the mesh of the trajectory's last frame (:func:`aseleaf.mesh.export`) and print its
    path.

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
        If the trajectory is not an aseleaf one or the suffix or ``--color-by`` is
        unknown (:func:`aseleaf.cli.main` makes it exit 2).
    """
    from .. import mesh

    path = mesh.export(args.traj, args.out, closed=args.closed, color_by=args.color_by)
    print(path)
    return 0
