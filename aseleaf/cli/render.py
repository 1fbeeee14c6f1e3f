"""``aseleaf render``: a lit 3-D view of a sheet, as the figures draw it"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

NAME = "render"
HELP = "a lit 3-D view of a sheet, as the figures draw it"


def add_arguments(parser) -> None:
    """Declare ``aseleaf render``'s arguments: the trajectory, the output file and the
    view (frame, colouring, elevation, azimuth, tiles, zoom, title, dpi).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, one of the subparsers of :func:`aseleaf.cli.main`.
    """
    parser.add_argument("traj")
    parser.add_argument("-o", "--out", help="PNG or PDF (default: beside the trajectory, .png)")
    parser.add_argument("--frame", type=int, default=-1, help="trajectory frame (default the last)")
    parser.add_argument("--color-by", default="height",
                        help="height, energy (per atom), overlaps, or a per-atom array of the "
                             "frame (default height)")
    parser.add_argument("--elev", type=float, default=35.0, help="view elevation, degrees")
    parser.add_argument("--azim", type=float, default=-60.0, help="view azimuth, degrees")
    parser.add_argument("--tiles", type=int, default=1,
                        help="periods of an x-periodic strip drawn side by side")
    parser.add_argument("--zoom", type=float, default=1.0, help="scale of the box in the figure")
    parser.add_argument("--title", help="title above the view")
    parser.add_argument("--dpi", type=int, default=150)


def run(args) -> int:
    """Draw a lit 3-D view of a frame (:func:`aseleaf.plots.render_sheet`) and print the
    file written.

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
        If ``--tiles`` or ``--dpi`` < 1, ``--zoom`` ≤ 0, the suffix is not an image
        one, or the file not an aseleaf trajectory.
    """
    from .. import plots
    from ..io import load

    out = plots.check_suffix(args.out or Path(args.traj).with_suffix(".png"))
    if args.tiles < 1 or not args.zoom > 0 or args.dpi < 1:
        raise InputError(f"--tiles and --dpi must be ≥ 1 and --zoom > 0, got {args.tiles}, "
                         f"{args.dpi}, {args.zoom}")
    atoms = load(args.traj, args.frame)
    # render_sheet refuses --tiles > 1 on a sheet that is not an x-periodic strip
    print(plots.render_sheet(atoms, out, color_by=args.color_by, elev=args.elev,
                             azim=args.azim, tiles=args.tiles, zoom=args.zoom,
                             title=args.title, dpi=args.dpi))
    return 0
