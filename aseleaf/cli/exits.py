"""The exit codes of the ``aseleaf`` command.

0 done (a relaxation converged); 2 bad input, in one line on stderr, never a
traceback; 3 a run that diverged (for ``sweep``: a point that failed, recorded as
such); 4 a relaxation that used its step budget without converging (its results
are written, and ``--resume`` with more ``relax.steps`` continues it); 130
stopped by Ctrl-C or SIGTERM after writing its state.
"""

EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3
EXIT_NOT_CONVERGED = 4
EXIT_INTERRUPTED = 130
