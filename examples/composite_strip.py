"""Fig. `composite_strip` of the paper, as ``aseleaf paper composite_strip``.

    python examples/composite_strip.py --out figures/ [--quick]
"""

import sys

from aseleaf.paper import script

if __name__ == "__main__":
    sys.exit(script("composite_strip"))
