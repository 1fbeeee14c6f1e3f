"""Exceptions: bad input and a relaxation that diverged.

The CLI turns :class:`InputError` into one line and exit code 2,
:class:`RelaxDiverged` into exit code 3."""


class InputError(ValueError):
    """Bad user input: the message names the bad value and what would be valid."""


class RelaxDiverged(RuntimeError):
    """A relaxation that blew up; ``atoms`` has been put back at the last good state."""


class MetricError(InputError):
    """A metric that is malformed or not positive definite on the sheet (aseleaf.metric)."""
