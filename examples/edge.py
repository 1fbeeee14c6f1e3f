"""Fig. `edge` of the paper, as ``aseleaf paper edge``: l^y against l^x of Eq. `r` at fixed λ.

    python examples/edge.py --out figures/ [--quick]
"""

import sys

from aseleaf.paper import script

if __name__ == "__main__":
    sys.exit(script("edge"))
