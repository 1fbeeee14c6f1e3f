"""One module per figure of the paper, each with ``make(out, quick=False) -> dict``."""
