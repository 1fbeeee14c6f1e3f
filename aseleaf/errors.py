"""Exceptions raised for bad input. The CLI turns these into one line and exit code 2."""


class InputError(ValueError):
    """Bad user input: the message names the bad value and what would be valid."""
