"""``aseleaf plot``: energy and fmax against optimizer step"""

from __future__ import annotations

from pathlib import Path

NAME = "plot"
HELP = "energy and fmax against optimizer step"


def add_arguments(parser) -> None:
    parser.add_argument("traj")
    parser.add_argument("--out", help="PNG or PDF (default: beside the trajectory)")


def run(args) -> int:
    from .. import plots
    from ..io import load

    load(args.traj, 0)  # not aseleaf's (e.g. an EMT run): the same refusal as info and export
    out = args.out or str(Path(args.traj).with_suffix(".png"))
    print(plots.convergence(args.traj, out))
    return 0
