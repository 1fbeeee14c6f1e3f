"""The ``aseleaf`` command's entry point: the parser built from :data:`COMMANDS`, and
:func:`main`, which turns bad input into one line and exit 2 and Ctrl-C into exit 130."""

from __future__ import annotations

import argparse
import contextlib
import sys

from ..errors import InputError
from . import export, info, paper, plot, relax, render, shoot, sweep, sweep_plot
from .exits import EXIT_BAD_INPUT, EXIT_INTERRUPTED

#: the subcommands, in the order ``aseleaf --help`` lists them
COMMANDS = (relax, shoot, paper, export, plot, render, sweep, sweep_plot, info)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_BAD_INPUT, f"aseleaf: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    """Run the command ``argv`` and return its exit code.

    Ctrl-C or SIGTERM at any moment (imports, kernel compilation, the start
    shape, the run) is one line on stderr and exit 130; an
    :class:`~aseleaf.errors.InputError` or an ``OSError`` is one line
    ``aseleaf: error: ...`` on stderr and exit 2, never a traceback.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``aseleaf`` (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code (:mod:`aseleaf.cli`): 0 done, 2 bad input, 3 diverged,
        4 not converged, 130 interrupted.

    Raises
    ------
    SystemExit
        From argparse, for ``--help``, ``--version`` and arguments it refuses
        (those with code 2).

    Examples
    --------
    >>> main(["export", "no-such.traj", "out.glb"])  # "aseleaf: error: ..." on stderr
    2
    """
    with _sigterm_interrupts():
        try:
            args = _parser().parse_args(argv)
            return int(args.func(args) or 0)
        except InputError as exc:
            msg = " ".join(str(exc).split()) if "\n" not in str(exc) else str(exc)
            print(f"aseleaf: error: {msg}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:
            print(f"aseleaf: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM outside a relaxation's loop
            print(f"aseleaf: stopped{': ' + str(exc) if str(exc) else ''}", file=sys.stderr)
            return EXIT_INTERRUPTED


@contextlib.contextmanager
def _sigterm_interrupts():
    """SIGTERM raises KeyboardInterrupt("SIGTERM") as Ctrl-C does (in the main thread only);
    a relaxation's loop installs its own handlers for both, which stop it cleanly."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handle(signum, frame):
        raise KeyboardInterrupt("SIGTERM")

    old = signal.signal(signal.SIGTERM, handle)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)




def _parser() -> _Parser:
    parser = _Parser(prog="aseleaf", description="Shapes of thin sheets with an imposed "
                     "metric (Marder, 'The Shape of the Edge of a Leaf').")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"aseleaf {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        p = sub.add_parser(command.NAME, help=command.HELP)
        command.add_arguments(p)
        p.set_defaults(func=command.run)
    return parser
