"""Sweep files for ``aseleaf sweep``: a relax config plus a ``[sweep]`` table, as points.

A sweep file is a config of ``aseleaf relax`` ([sheet], [metric], [relax],
[start]) with one more table::

    [sweep]
    name = "flower_k"                                   # optional; default: the file's stem
    grid = { "metric.k" = [0.05, 0.2], "relax.seed" = [0, 1, 2] }   # Cartesian product
    zip  = { "sheet.nx" = [48, 96], "sheet.period" = [40.0, 80.0] }  # paired, equal lengths
    stability = true     # optional: λ_min of the Hessian at each end state (saddles flagged)

Both at once give grid × zip. Each point is the base config with its dotted
keys set, validated in full by :func:`aseleaf.config.parse_config` before
any work starts, with its metric checked on its sheet as ``aseleaf relax``
checks it (:func:`aseleaf.config.sheet_problems`) and a ``relax.initial``
trajectory read; the bad points end in one :class:`InputError` naming each
point, its keys and what is wrong. A point's id, :func:`point_hash`, is a stable hash of
its validated config (defaults filled in), so two files that spell the same
run differently give it the same id.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import RunConfig, parse_config, read_toml, sheet_problems
from ..errors import InputError

__all__ = ["Point", "Sweep", "load_sweep", "parse_sweep", "expand", "point_hash", "column"]

SECTIONS = ("sheet", "metric", "relax", "start")
SWEEP_KEYS = ("name", "grid", "zip", "stability")


@dataclass(frozen=True)
class Point:
    """One run of a sweep: its index, the swept values (dotted keys) and its config.

    Parameters
    ----------
    index : int
        Position of the point in the sweep, from 0 (grid first key slowest, then zip).
    values : dict of str to Any
        The swept values of this point, by dotted key (``"metric.R"``).
    config : RunConfig
        The point's validated config: the base config with ``values`` set.
    """

    index: int
    values: dict[str, Any]
    config: RunConfig

    @property
    def hash(self) -> str:
        return point_hash(self.config)

    def label(self) -> str:
        return ", ".join(f"{k} = {v!r}" for k, v in self.values.items())


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: its name, the swept dotted keys and every point.

    Parameters
    ----------
    name : str
        The sweep's name (``sweep.name``, by default the file's stem).
    keys : tuple of str
        The swept dotted keys, in the order of each point's ``values``.
    points : tuple of Point
        Every point, in index order.
    stability : bool, optional
        Record the lowest eigenvalue of the Hessian of each point's end state
        (``sweep.stability``; default False).
    """

    name: str
    keys: tuple[str, ...]
    points: tuple[Point, ...]
    #: record the lowest eigenvalue of the Hessian of each point's end state
    stability: bool = False


def point_hash(config: RunConfig | dict[str, Any]) -> str:
    """16 hex digits of SHA-256 over the config's canonical JSON (sorted keys).

    The first 16 that do not read as a number (ase.db refuses a string such as
    "399017443e781084", which float() reads): one config in a thousand or so
    skips to the next 16.

    Parameters
    ----------
    config : RunConfig or dict
        A validated config (hashed as :meth:`RunConfig.todict`), or its dict.

    Returns
    -------
    str
        16 characters: hex digits, or ``"h"`` and 15 hex digits if no 16 of the digest
        avoid reading as a number.

    Examples
    --------
    >>> from aseleaf.sweep.spec import point_hash
    >>> point_hash({"a": 1})
    '015abd7f5cc57a2d'
    """
    d = config.todict() if isinstance(config, RunConfig) else config
    text = json.dumps(d, sort_keys=True, separators=(",", ":"), default=str)
    digest = hashlib.sha256(text.encode()).hexdigest()
    for k in range(0, len(digest) - 15, 16):
        if not _reads_as_number(digest[k:k + 16]):
            return digest[k:k + 16]
    return "h" + digest[:15]


def _reads_as_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def column(dotted: str) -> str:
    """The ase.db key of a swept dotted key: ``metric.R`` -> ``metric_R``.

    Parameters
    ----------
    dotted : str
        A dotted config key, ``section.key``.

    Returns
    -------
    str
        The key with each ``.`` replaced by ``_``.

    Examples
    --------
    >>> from aseleaf.sweep.spec import column
    >>> column("metric.R")
    'metric_R'
    """
    return dotted.replace(".", "_")


def load_sweep(path: str | Path, force: bool = False) -> Sweep:
    """Read a sweep file and validate every point (see the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        The sweep file (TOML). Relative paths inside it are taken from its folder; its
        stem is the sweep's name unless ``sweep.name`` is given.
    force : bool, optional
        Accept points whose memory estimate exceeds the memory available here.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    InputError
        If the file cannot be read or parsed, or if any point is invalid (one error
        naming every bad point).
    """
    path = Path(path)
    return parse_sweep(read_toml(path, "sweep"), base=path.parent, name=path.stem, force=force)


def parse_sweep(data: dict[str, Any], base: Path | None = None, name: str = "sweep",
                force: bool = False) -> Sweep:
    """A :class:`Sweep` from a parsed sweep file; one :class:`InputError` naming every bad
    point. A point whose memory estimate exceeds the memory available here is bad unless
    ``force`` (:func:`aseleaf.memory.check`, done before its sheet is checked).

    Parameters
    ----------
    data : dict
        The parsed sweep file: the config tables and a ``sweep`` table.
    base : pathlib.Path or None, optional
        Folder that relative paths of the config (e.g. ``relax.initial``) are taken from.
    name : str, optional
        The sweep's name when ``sweep.name`` is not given (default ``"sweep"``).
    force : bool, optional
        Accept points whose memory estimate exceeds the memory available here.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    InputError
        If the ``sweep`` table is missing or malformed, or if any point is invalid.
    """
    data = dict(data)
    table = data.pop("sweep", None)
    if not isinstance(table, dict):
        raise InputError("a sweep file needs a [sweep] table with grid = {...} and/or "
                         "zip = {...} of dotted config keys, e.g. grid = { \"metric.R\" = "
                         "[20.0, 30.0] }")
    unknown = sorted(set(table) - set(SWEEP_KEYS))
    if unknown:
        raise InputError(f"unknown key sweep.{unknown[0]}; valid keys are "
                         f"{', '.join(SWEEP_KEYS)}")
    name = table.get("name", name)
    if not isinstance(name, str) or not name:
        raise InputError(f"sweep.name = {name!r} should be a non-empty string")
    stability = table.get("stability", False)
    if not isinstance(stability, bool):
        raise InputError(f"sweep.stability = {stability!r} should be true or false")
    combos = expand(table.get("grid", {}), table.get("zip", {}))
    keys = tuple(combos[0]) if combos else ()
    points, bad, checked = [], [], {}
    for i, values in enumerate(combos):
        try:
            points.append(_point(i, len(combos), values, data, base, checked, force))
        except InputError as exc:
            bad.append(str(exc))
    if len(bad) == 1:
        raise InputError(bad[0])
    if bad:
        raise InputError(f"{len(bad)} of {len(combos)} points are invalid:\n  - "
                         + "\n  - ".join(bad))
    return Sweep(name=name, keys=keys, points=tuple(points), stability=stability)


def expand(grid: Any, zipped: Any) -> list[dict[str, Any]]:
    """The swept values of every point: grid (product, first key slowest) × zip (paired).

    Parameters
    ----------
    grid : dict of str to list
        ``sweep.grid``: dotted keys to the lists whose Cartesian product is swept.
    zipped : dict of str to list
        ``sweep.zip``: dotted keys to lists of equal length, swept together.

    Returns
    -------
    list of dict
        One dict of dotted key to value per point, for each grid combination every
        zip entry in turn.

    Raises
    ------
    InputError
        If a table is not a dict of dotted ``section.key`` to non-empty lists, a key is
        in both, both are empty, or the zip lists differ in length.

    Examples
    --------
    >>> from aseleaf.sweep.spec import expand
    >>> expand({"metric.k": [0.05, 0.2]}, {"sheet.nx": [48, 96], "sheet.period": [40.0, 80.0]})
    ... # doctest: +NORMALIZE_WHITESPACE
    [{'metric.k': 0.05, 'sheet.nx': 48, 'sheet.period': 40.0},
     {'metric.k': 0.05, 'sheet.nx': 96, 'sheet.period': 80.0},
     {'metric.k': 0.2, 'sheet.nx': 48, 'sheet.period': 40.0},
     {'metric.k': 0.2, 'sheet.nx': 96, 'sheet.period': 80.0}]
    """
    for what, table in (("grid", grid), ("zip", zipped)):
        if not isinstance(table, dict):
            raise InputError(f"sweep.{what} should be a table of dotted keys to lists, got "
                             f"{table!r}")
        for key, values in table.items():
            _check_key(what, key)
            if not isinstance(values, list) or not values:
                raise InputError(f"sweep.{what}.{key!r} = {values!r} should be a non-empty "
                                 "list of values")
    both = sorted(set(grid) & set(zipped))
    if both:
        raise InputError(f"{both[0]!r} is in both sweep.grid and sweep.zip; give it once")
    if not grid and not zipped:
        raise InputError("the [sweep] table sweeps nothing: give grid = {...} and/or zip = {...}")
    lengths = {key: len(v) for key, v in zipped.items()}
    if len(set(lengths.values())) > 1:
        raise InputError("the lists of sweep.zip must have equal lengths, got "
                         + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
    grid_part = [dict(zip(grid, c, strict=True)) for c in itertools.product(*grid.values())]
    zip_part = [dict(zip(zipped, c, strict=True)) for c in zip(*zipped.values(), strict=True)]
    return [{**g, **z} for g in grid_part for z in (zip_part or [{}])]


def _check_key(what: str, key: str) -> None:
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in SECTIONS or not parts[1]:
        raise InputError(f"sweep.{what} key {key!r} is not a dotted config key "
                         f"section.key with section one of {', '.join(SECTIONS)} "
                         "(e.g. \"metric.R\", \"relax.seed\")")


def _point(index: int, n: int, values: dict[str, Any], base_config: dict[str, Any],
           base: Path | None, checked: dict[str, list[str]], force: bool = False) -> Point:
    """Point ``index``: the base config with ``values`` set, validated, its memory estimated
    and its metric checked on its sheet (``checked``: the problems of each sheet and metric
    checked so far)."""
    from ..memory import check as check_memory

    data = {s: dict(t) if isinstance(t, dict) else t for s, t in base_config.items()}
    for dotted, value in values.items():
        section, key = dotted.split(".")
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise InputError(f"point {index + 1} of {n}: [{section}] must be a table")
        table[key] = value
    label = ", ".join(f"{k} = {v!r}" for k, v in values.items())
    try:
        config = parse_config(data, base=base)
        check_memory(config, force=force)  # before sheet_problems allocates the sheet's rows
        sheet = json.dumps([config.sheet, config.metric], sort_keys=True, default=str)
        if sheet not in checked:
            checked[sheet] = sheet_problems(config)
        if checked[sheet]:
            raise InputError("; ".join(checked[sheet]))
    except InputError as exc:
        msg = str(exc).replace("invalid config, ", "").replace("\n  - ", "; ")
        msg = msg.removeprefix("invalid config: ")
        raise InputError(f"point {index + 1} of {n} ({label}): {msg}") from None
    return Point(index=index, values=dict(values), config=config)
