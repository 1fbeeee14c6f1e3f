"""``aseleaf.load``: a sheet with its calculator, from a trajectory or from a sweep's row.

``load("leaf.traj")`` is :func:`aseleaf.io.load` (a frame, default the last).
``load("results.db@id=4")`` — TARGET@QUERY, the selection ``ase gui`` takes,
with TARGET a sweep's ``--db`` (SQLite ``.db`` or ``postgresql://...``) and
QUERY an ase.db query that selects one row (``id=4``,
``point=3f2a9c01b7d4e5f6``) — rebuilds the row's sheet from its config
(``row.data["config"]``) with a live LeafCalculator at the row's positions
and cell, so the row can be relaxed further or analysed; ``atoms.info``
holds the row's id and key-value pairs.
"""

from __future__ import annotations

from pathlib import Path

from ase import Atoms

from .errors import InputError
from .io import load as load_trajectory

__all__ = ["load", "split_row"]


def split_row(source: str | Path) -> tuple[str, str] | None:
    """Split a ``TARGET@QUERY`` row source.

    Parameters
    ----------
    source : str or Path
        A trajectory path, or a sweep database and an ase.db query.

    Returns
    -------
    tuple of str or None
        (TARGET, QUERY); None for a file path.
    """
    from .sweep.db import is_postgres

    text = str(source)
    target, at, query = text.rpartition("@")
    if not at or not (target.endswith(".db") or is_postgres(target) and "=" in query):
        return None
    return target, query


def load(source: str | Path, index: int = -1) -> Atoms:
    """The sheet of a trajectory frame or of one sweep row, with a live LeafCalculator.

    Parameters
    ----------
    source : str or Path
        A trajectory written by aseleaf, or ``TARGET@QUERY`` (module docstring).
    index : int
        The trajectory frame; default the last.

    Returns
    -------
    ase.Atoms
        The sheet, ready to relax further or analyse; for a row, ``atoms.info``
        holds its id and key-value pairs.

    Raises
    ------
    InputError
        For a missing or foreign file, or a query that selects no row or several.
    """
    row_source = split_row(source)
    if row_source is None:
        return load_trajectory(source, index)
    return _load_row(*row_source)


def _load_row(target: str, query: str) -> Atoms:
    from .config import parse_config
    from .sweep.db import connect

    db = connect(target, must_exist=True)
    try:
        found = list(db.select(query or None, limit=3))
    except (ValueError, KeyError) as exc:
        raise InputError(f"{target}@{query}: bad query ({exc}); write it as ase db does, "
                         "e.g. id=4 or point=HASH") from None
    where = f"{target}@{query}"
    if len(found) != 1:
        ids = ", ".join(f"id={r.id}" for r in found)
        raise InputError(f"{where}: no row matches" if not found else
                         f"{where}: several rows match ({ids}{', ...' if len(found) > 2 else ''}"
                         "); select one, e.g. by id")
    row = found[0]
    config = (row.get("data") or {}).get("config")
    if not isinstance(config, dict):
        raise InputError(f"{where}: row id={row.id} holds no aseleaf config (row.data['config']"
                         "); it was not written by aseleaf sweep")
    atoms = parse_config(config, files=False).build()
    if row.natoms != len(atoms):
        status = row.get("status", "?")
        raise InputError(f"{where}: row id={row.id} ({status}) holds {row.natoms} atoms, its "
                         f"config's sheet {len(atoms)}" + (f"; error: {row.error}"
                                                           if row.get("error") else ""))
    atoms.positions, atoms.cell = row.positions, row.cell
    atoms.info.update(dict(row.key_value_pairs), db_id=row.id)
    return atoms
