"""``aseleaf export``: a relaxed sheet as a mesh (GLB, PLY, STL, OBJ)"""

from __future__ import annotations

NAME = "export"
HELP = "write a relaxed sheet as a mesh (GLB, PLY, STL, OBJ)"


def add_arguments(parser) -> None:
    parser.add_argument("traj")
    parser.add_argument("out", help="mesh file; the suffix picks the format")
    parser.add_argument("--closed", action="store_true", help="both faces closed into a solid")
    parser.add_argument("--color-by", default="energy", help="energy or height (default energy)")


def run(args) -> int:
    from .. import mesh

    path = mesh.export(args.traj, args.out, closed=args.closed, color_by=args.color_by)
    print(path)
    return 0
