"""Fig. `Membrane_setup` of the paper: a 600 × 60 × 2 sheet stretched at one edge.

    python examples/membrane_setup.py --out figures/ [--quick]

Same as ``aseleaf paper Membrane_setup --out figures/``. The full size (72,000
atoms) is resumable: stop it at any time and run the same command again; it
continues from the checkpoint ``Membrane_setup.npz`` in ``--out``.
"""

import argparse
import dataclasses
import json
from pathlib import Path

from aseleaf.figures import membrane_setup


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures", help="output folder (default: figures)")
    parser.add_argument("--quick", action="store_true",
                        help="a 120 × 20 × 2 sheet, decay lengths scaled by 1/3 (under a minute)")
    parser.add_argument("--final-steps", type=int, help="step budget at the full metric")
    parser.add_argument("--progress", action="store_true", help="show a progress bar")
    args = parser.parse_args(argv)
    setup = membrane_setup.QUICK if args.quick else membrane_setup.FULL
    if args.final_steps:
        setup = dataclasses.replace(setup, final_steps=args.final_steps)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = membrane_setup.make(out, quick=args.quick, setup=setup, progress=args.progress)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
