"""Fig. `strip_comparison` of the paper, as ``aseleaf paper strip_comparison``.

    python examples/strip_comparison.py --out figures/ [--quick]
"""

import sys

from aseleaf.paper import script

if __name__ == "__main__":
    sys.exit(script("strip_comparison"))
