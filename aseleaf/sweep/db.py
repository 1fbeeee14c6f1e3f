"""The results of ``aseleaf sweep`` in ase.db: one row per point, SQLite or PostgreSQL.

A row holds the relaxed Atoms with a single-point calculator (``row.energy``,
and ``row.fmax`` from its forces: ase.db reserves the ``fmax`` key for that
column), and key-value pairs:

* ``point`` — :func:`aseleaf.sweep.point_hash` of the point's full config;
  ``sweep`` — the sweep's name; ``status`` — "done" or "failed";
  ``error`` — why, on a failed row;
* ``converged``, ``steps``, ``wall_s`` (the worker's wall time for the point);
* each swept key with its dots as underscores (``metric_R``, ``relax_seed``);
* the measures of :func:`aseleaf.sweep.point.measures` (``ripples``,
  ``rim_radius``, ``bound``, ... for cylinders; ``period`` for x-periodic strips);
* for each named [[stage]] NAME, the state at its end: ``NAME_energy``,
  ``NAME_fmax``, ``NAME_steps`` (counted from the first stage's start),
  ``NAME_converged`` and ``NAME_`` + each measure (``shallow_ripples``).

``row.data`` holds ``config`` (the full validated config), ``measures`` and,
with stages, ``stages`` (one record a stage).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..errors import InputError
from .spec import Point, Sweep, column

__all__ = ["connect", "done_points", "write_result", "update_measures", "rows", "aggregate",
           "is_postgres"]

POSTGRES = ("postgresql://", "postgres://")


def is_postgres(target: str) -> bool:
    """Whether ``target`` names a PostgreSQL database rather than a SQLite file.

    Parameters
    ----------
    target : str
        A ``--db`` target: a ``.db`` path or a ``postgresql://`` (``postgres://``) URL.

    Returns
    -------
    bool
        True when ``target`` starts with ``postgresql://`` or ``postgres://``.

    Examples
    --------
    >>> from aseleaf.sweep.db import is_postgres
    >>> is_postgres("postgresql://me@host:5432/leaf"), is_postgres("results.db")
    (True, False)
    """
    return str(target).startswith(POSTGRES)


def connect(target: str | Path, must_exist: bool = False):
    """An ase.db database for TARGET, reachable now, or an :class:`InputError` saying why.

    Parameters
    ----------
    target : str or pathlib.Path
        A SQLite file ending in ``.db`` (its folder must exist), or a
        ``postgresql://user@host:port/dbname`` URL.
    must_exist : bool, optional
        A SQLite file that is not there is an error (for commands that read one), not a
        new empty database.

    Returns
    -------
    ase.db.core.Database
        The connected database (SQLite without ase.db's lock file).

    Raises
    ------
    InputError
        If the PostgreSQL backend is missing or the server cannot be reached, or the
        SQLite path does not end in ``.db``, its folder (or, with ``must_exist``, the
        file) does not exist, or it is not a readable ase.db file.
    """
    from ase.db import connect as ase_connect

    target = str(target)
    if is_postgres(target):
        try:
            db = ase_connect(target)
            db.count()
        except ImportError as exc:
            raise InputError(f"--db {target!r} needs ase.db's PostgreSQL backend: pip install "
                             f"'aseleaf[postgres]' (ase-db-backends, psycopg2-binary); {exc}"
                             ) from None
        except Exception as exc:  # psycopg2.OperationalError and kin
            raise InputError(f"cannot reach the PostgreSQL database {target!r}: "
                             f"{' '.join(str(exc).split())}") from None
        return db
    path = Path(target)
    if path.suffix != ".db":
        raise InputError(f"--db {target!r}: give a SQLite file ending in .db (ase db and "
                         "ase gui know it by that) or postgresql://user@host:port/dbname")
    if not path.parent.is_dir():
        raise InputError(f"--db {target!r}: no such folder {str(path.parent)!r}")
    if must_exist and not path.is_file():
        raise InputError(f"no such database: {target!r} (a sweep's --db writes one)")
    try:
        # SQLite's own locks, which the kernel drops with a killed process: ase.db's extra
        # lock file (results.db.lock) outlives a client SIGKILLed mid-write, and the next
        # run would wait for it forever (seen: a resumed sweep hung in Lock.acquire)
        db = ase_connect(str(path), type="db", use_lock_file=False)
        db.count()
    except Exception as exc:
        raise InputError(f"--db {target!r} is not a readable ase.db SQLite file: {exc}") from None
    return db


def done_points(db) -> set[str]:
    """The ``point`` hashes of every row with status "done".

    Parameters
    ----------
    db : ase.db.core.Database
        A database from :func:`connect`.

    Returns
    -------
    set of str
        The :func:`~aseleaf.sweep.spec.point_hash` of each finished point.
    """
    return {row.get("point") for row in db.select(status="done")}


def _kv(value: Any) -> Any:
    """A value ase.db can keep as a key-value pair (bool, int, float, str), or None."""
    import numpy as np

    if isinstance(value, bool | np.bool_):  # NumPy 2 names np.bool_ "bool", not "bool_"
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(float(value)) else None
    if isinstance(value, str):
        return value
    if value is None:
        return None
    return json.dumps(value, default=str)  # lists such as start.modes


def _flat(measures: dict[str, Any]) -> dict[str, Any]:
    """The measures a row keeps as key-value pairs: tables (lists of dicts) stay in its data."""
    return {k: v for k, v in measures.items()
            if not (isinstance(v, list) and v and isinstance(v[0], dict))}


def write_result(db, sweep: Sweep, point: Point, result: dict[str, Any]) -> int:
    """Write ``point``'s row from a :func:`aseleaf.sweep.point.run_point` result, replacing any
    earlier row of the same point (a failed one being retried) in one transaction.

    Parameters
    ----------
    db : ase.db.core.Database
        A database from :func:`connect`.
    sweep : Sweep
        The sweep the point belongs to (its name is the row's ``sweep``).
    point : Point
        The point.
    result : dict
        What :func:`~aseleaf.sweep.point.run_point` returned: ``status`` and, as
        available, ``converged``, ``steps``, ``wall_s``, ``measures``, ``stages``,
        ``error`` and ``atoms``.

    Returns
    -------
    int
        The id of the new row.
    """
    from ase import Atoms

    kvp = {"point": point.hash, "sweep": sweep.name, "status": result["status"]}
    for dotted, value in point.values.items():
        kvp[column(dotted)] = value
    for key in ("converged", "steps", "wall_s"):
        kvp[key] = result.get(key)
    kvp.update(_flat(result.get("measures", {})))
    for st in result.get("stages", []):
        if st.get("name"):
            kvp.update({f"{st['name']}_{k}": st[k] for k in ("energy", "fmax", "steps",
                                                                "converged")})
            kvp.update({f"{st['name']}_{k}": v for k, v in _flat(st["measures"]).items()})
    if result.get("error"):
        kvp["error"] = result["error"][:500]
    kvp = {k: v for k, v in ((k, _kv(v)) for k, v in kvp.items()) if v is not None}
    data = {"config": point.config.todict(), "measures": result.get("measures", {})}
    if result.get("stages"):
        data["stages"] = result["stages"]
    if result.get("error"):
        data["error"] = result["error"]
    atoms = result.get("atoms")
    with db:
        old = [row.id for row in db.select(point=point.hash)]
        new = db.write(atoms if atoms is not None else Atoms(), key_value_pairs=kvp,
                       data=json.loads(json.dumps(data, default=str)))
        if old:  # after the write: ase.db's SQLite delete commits (its VACUUM) at once
            db.delete(old)
    return new


def update_measures(db, row_id: int, measures: dict[str, Any]) -> None:
    """Replace the measures of row ``row_id`` (its key-value pairs and data) with ``measures``,
    in one transaction.

    Parameters
    ----------
    db : ase.db.core.Database
        A database from :func:`connect`.
    row_id : int
        The row's id.
    measures : dict
        The new measures (:func:`~aseleaf.sweep.point.measures`); tables (lists of dicts)
        go only into the row's data.
    """
    row = db.get(id=row_id)
    data = dict(row.data)
    data["measures"] = json.loads(json.dumps(measures, default=str))
    kvp = {k: v for k, v in ((k, _kv(v)) for k, v in _flat(measures).items()) if v is not None}
    with db:
        db.update(row_id, data=data, **kvp)


def rows(db, query: str | None = None) -> list[dict[str, Any]]:
    """The key-value pairs (and ``energy``) of every "done" row matching an ase.db query.

    Parameters
    ----------
    db : ase.db.core.Database
        A database from :func:`connect`.
    query : str or None, optional
        An ase.db query, e.g. ``"sweep=flower_k,sheet_layers=2"``; None: every row.

    Returns
    -------
    list of dict
        One dict a row: its key-value pairs, ``energy`` (𝒦a³, if the row has one) and
        ``natoms``.

    Raises
    ------
    InputError
        If ase.db cannot parse ``query``.
    """
    try:
        found = list(db.select(query or None, status="done"))
    except (ValueError, KeyError) as exc:
        raise InputError(f"bad query {query!r}: {exc}; write it as ase db does, e.g. "
                         "'sweep=flower_k,sheet_layers=2'") from None
    out = []
    for row in found:
        d = dict(row.key_value_pairs)
        if row.get("energy") is not None:
            d["energy"] = row.energy
        d["natoms"] = row.natoms
        out.append(d)
    return out


def aggregate(table: list[dict[str, Any]], x: str, y: str, by: str | None = None,
              lowest: str | None = None) -> list[dict[str, Any]]:
    """Mean, min, max and count of ``y`` over the rows of each (``by``, ``x``), sorted.

    With ``lowest`` (a key, e.g. ``energy``), each group gives the ``y`` of its row of
    lowest ``lowest`` instead (mean = min = max, std 0; n still counts the group's rows):
    the lowest of several starts of one point.

    Parameters
    ----------
    table : list of dict
        Rows, as from :func:`rows`; rows missing ``x``, ``y`` (or ``lowest``) are skipped.
    x, y : str
        The keys of the abscissa and of the value aggregated.
    by : str or None, optional
        A key whose values split the rows into series.
    lowest : str or None, optional
        A key to rank each group's rows by, as above.

    Returns
    -------
    list of dict
        One dict a group, keys ``by``, ``x``, ``mean``, ``min``, ``max``, ``std``
        (sample standard deviation, 0 for one row) and ``n``, sorted by ``by`` (numbers
        first) then ``x``.

    Raises
    ------
    InputError
        If ``table`` is empty, or ``x``, ``y``, ``by`` or ``lowest`` is not a key of it.

    Examples
    --------
    >>> from aseleaf.sweep.db import aggregate
    >>> table = [{"metric_R": 20.0, "energy": 1.5}, {"metric_R": 20.0, "energy": 1.0},
    ...          {"metric_R": 30.0, "energy": 2.0}]
    >>> [(g["x"], g["mean"], g["n"]) for g in aggregate(table, "metric_R", "energy")]
    [(20.0, 1.25, 2), (30.0, 2.0, 1)]
    """
    if not table:
        raise InputError("no finished rows to plot (status=done) in this database or query")
    keys = set().union(*table)
    for name, key in (("--x", x), ("--y", y), ("--by", by), ("--lowest", lowest)):
        if key is not None and key not in keys:
            raise InputError(f"{name} {key!r} is not a key of these rows; keys are "
                             f"{', '.join(sorted(keys))}")
    groups: dict[tuple, list[tuple[float, float]]] = {}
    for r in table:
        if r.get(x) is None or r.get(y) is None or (lowest and r.get(lowest) is None):
            continue
        rank = float(r[lowest]) if lowest else 0.0
        groups.setdefault((r.get(by) if by else None, r[x]), []).append((rank, float(r[y])))
    out = []
    for (b, xv), pairs in groups.items():
        v = [min(pairs)[1]] if lowest else [p[1] for p in pairs]
        out.append({"by": b, "x": xv, "mean": sum(v) / len(v), "min": min(v), "max": max(v),
                    "std": _std(v), "n": len(pairs)})
    return sorted(out, key=lambda d: (_order(d["by"]), d["x"]))


def _order(v: Any) -> tuple:
    """Sort key of a ``by`` value: numbers in numeric order, then the rest by their text."""
    number = isinstance(v, int | float) and not isinstance(v, bool)
    return (0, v, "") if number else (1, 0, str(v))


def _std(v: list[float]) -> float:
    m = sum(v) / len(v)
    return math.sqrt(sum((a - m) ** 2 for a in v) / (len(v) - 1)) if len(v) > 1 else 0.0
