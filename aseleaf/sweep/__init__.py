"""Sweeps: ``aseleaf sweep`` relaxes every point of a sweep file on Dask, into ase.db.

* :mod:`aseleaf.sweep.spec` — sweep files: a relax config plus a ``[sweep]``
  table, expanded into points (:func:`load_sweep`, :class:`Sweep`, :class:`Point`);
* :mod:`aseleaf.sweep.point` — one point on its worker, relaxed stage by stage
  and measured (:func:`~aseleaf.sweep.point.run_point`): the science;
* :mod:`aseleaf.sweep.run` — the Dask plumbing: a local or remote cluster, the
  points sent, each result written as it arrives (:func:`~aseleaf.sweep.run.run_sweep`);
* :mod:`aseleaf.sweep.db` — the results in ase.db, SQLite or PostgreSQL.

The names of :mod:`aseleaf.sweep.spec` are re-exported here, as ``aseleaf.sweep``
had them; ``aseleaf.sweep_db`` and ``aseleaf.sweep_run`` still import, with a
DeprecationWarning, for one release.
"""

from .spec import Point, Sweep, column, expand, load_sweep, parse_sweep, point_hash

__all__ = ["Point", "Sweep", "load_sweep", "parse_sweep", "expand", "point_hash", "column"]
