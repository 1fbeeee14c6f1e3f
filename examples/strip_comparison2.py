"""Fig. `strip_comparison2` of the paper, as ``aseleaf paper strip_comparison2``.

    python examples/strip_comparison2.py --out figures/ [--quick]
"""

import sys

from aseleaf.paper import script

if __name__ == "__main__":
    sys.exit(script("strip_comparison2"))
