"""The ``aseleaf`` command: one module per subcommand, each with ``add_arguments`` and ``run``.

Usage::

    aseleaf relax CONFIG.toml --out DIR    relax a sheet; DIR/leaf.traj, leaf.glb, summary.json
    aseleaf relax --resume DIR             continue a stopped run from DIR/checkpoint.npz
    aseleaf info X.traj                    what a trajectory holds, overlaps, self-intersections
    aseleaf shoot --sqrt-g0 4/3 --theta-f pi [--json]   Euler–Lagrange solution (Eq. VAR4)
    aseleaf paper NAME --out DIR [--quick] [--contact]   a figure of the paper by its label (--list)
    aseleaf export X.traj leaf.glb         mesh of a relaxed sheet (GLB, PLY, STL, OBJ)
    aseleaf plot X.traj [--out PNG]        energy and fmax against optimizer step
    aseleaf sweep SWEEP.toml --db TARGET [--workers N] [--scheduler ADDRESS]
                                           relax every point of a sweep on Dask into ase.db
    aseleaf sweep-plot TARGET --x KEY --y KEY [--by KEY] [--where QUERY] [--out PNG]
                                           mean and spread of one key against another

Exit codes: 0 done (a relaxation converged); 2 bad input, in one line on
stderr, never a traceback; 3 a run that diverged (for ``sweep``: a point
that failed, recorded as such); 4 a relaxation that used
its step budget without converging (its results are written, and
``--resume`` with more ``relax.steps`` continues it); 130 stopped by Ctrl-C
or SIGTERM after writing its state.
"""

from .exits import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_INTERRUPTED, EXIT_NOT_CONVERGED
from .main import main

__all__ = ["main", "EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_NOT_CONVERGED", "EXIT_INTERRUPTED"]
