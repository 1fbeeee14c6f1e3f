"""Fig. `edge` of the paper: l^y against l^x of Eq. `r` for several √g0 at fixed λ.

    python examples/edge.py --out figures/ [--quick]

Same as ``aseleaf paper edge --out figures/``.
"""

import argparse
import json
from pathlib import Path

from aseleaf.figures import edge


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures", help="output folder (default: figures)")
    parser.add_argument("--quick", action="store_true", help="fewer points along each curve")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = edge.make(out, quick=args.quick)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
