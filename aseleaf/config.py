"""TOML run configurations for ``aseleaf relax``: parsed, then validated in full.

Every error in a config is collected and reported at once, before any work
starts. Sections and keys (every key optional but the metric)::

    [sheet]   geometry, nx, ny, layers, period, origin, a, K
    [metric]  sqrt_gxx = "expression"  |  kind = ..., with that kind's keys
    [relax]   optimizer, fmax, steps, free_period, initial, seed, noise,
              maxstep, traj_interval, checkpoint_interval, checkpoint_seconds,
              escape (step off saddles: aseleaf.relax(escape=True), every stage)
    [start]   the options of the start named by relax.initial (aseleaf.starts),
              e.g. modes = [[6, 0.7, 12.0], [2, 0.3, 36.0]] for "waves";
              its seed and noise are relax.seed and relax.noise
    [contact] self-contact (aseleaf.contact), on when the section is there:
              radius, stiffness, exclusion, skin (each optional; defaults
              a, 1, 4a, 0.5a); an empty [contact] takes the defaults
    [[stage]] further relaxations, in order, each from where the last ended:
              optimizer, fmax, steps, maxstep, traj_interval (default: [relax]'s),
              and name, under which ``aseleaf sweep`` records the state at its end
              (``aseleaf relax`` and ``aseleaf sweep`` both run the stages)

A config with stages relaxes [relax] first (stage 0), then each [[stage]]:
FIRE to fmax 1e-3, then LBFGS to finish, then a deep LBFGS stage to 1e-4 is

    [relax]
    optimizer = "FIRE"
    fmax = 1e-3
    steps = 15000

    [[stage]]
    name = "shallow"          # the state at fmax 1e-3, in shallow_* keys
    optimizer = "LBFGS"
    steps = 5000

    [[stage]]
    optimizer = "LBFGS"
    fmax = 1e-4
    steps = 3000
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError
from .settings import RelaxSettings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["RunConfig", "load_config", "read_toml", "parse_config", "sheet_problems",
           "DEFAULTS"]

def _relax_defaults() -> dict[str, Any]:
    """[relax]'s defaults: :class:`~aseleaf.settings.RelaxSettings`'s (the one source), but a
    config starts its new sheet flat; [start] holds the start's options."""
    out = RelaxSettings().todict()
    del out["start_options"]
    return {**out, "initial": "flat"}


DEFAULTS: dict[str, dict[str, Any]] = {
    "sheet": {"geometry": "strip", "nx": 200, "ny": 12, "layers": 2, "period": None,
              "origin": "center", "a": 1.0, "K": 1.0},
    "relax": _relax_defaults(),
}
#: the keys a [[stage]] table may set; the others are [relax]'s for every stage
STAGE_KEYS = ("name", "optimizer", "fmax", "steps", "maxstep", "traj_interval")
_TYPES = {
    "name": str, "geometry": str, "nx": int, "ny": int, "layers": int, "period": (int, float),
    "origin": str, "a": (int, float), "K": (int, float), "optimizer": str, "fmax": (int, float),
    "steps": int, "free_period": bool, "escape": bool, "initial": str, "seed": int,
    "noise": (int, float),
    "maxstep": (int, float), "traj_interval": int, "checkpoint_interval": int,
    "checkpoint_seconds": (int, float),
}


@dataclass
class RunConfig:
    """A validated configuration: sheet and relax options with defaults filled in.

    Parameters
    ----------
    sheet : dict
        [sheet], defaults filled in: the :class:`~aseleaf.lattice.SheetSpec` fields and
        ``K`` (𝒦).
    metric : dict
        [metric], validated and in the canonical form of
        :func:`aseleaf.metric.from_dict` (a ``file`` made absolute).
    relax : dict
        [relax], defaults filled in (a relative ``initial`` trajectory made absolute).
    start : dict, optional
        [start]: options of the ``relax.initial`` start.
    source : dict, optional
        The config as written, for summary.json.
    contact : dict of str to float or None, optional
        [contact], resolved; None: no self-contact.
    stages : list of dict, optional
        The [[stage]] tables, each with every key of STAGE_KEYS but name filled in.
    """

    sheet: dict[str, Any]
    metric: dict[str, Any]
    relax: dict[str, Any]
    start: dict[str, Any] = field(default_factory=dict)  # options of the relax.initial start
    source: dict[str, Any] = field(default_factory=dict)  # as written, for summary.json
    contact: dict[str, float] | None = None  # [contact], resolved; None: no self-contact
    #: the [[stage]] tables, each with every key of STAGE_KEYS but name filled in
    stages: list[dict[str, Any]] = field(default_factory=list)

    def todict(self) -> dict[str, Any]:
        out = {"sheet": self.sheet, "metric": self.metric, "relax": self.relax}
        if self.start:
            out["start"] = self.start
        if self.contact is not None:
            out["contact"] = self.contact
        if self.stages:
            out["stage"] = self.stages
        return out

    def stage_settings(self, k: int = 0):
        """The :class:`~aseleaf.settings.RelaxSettings` of stage ``k``: [relax] (k = 0, from
        its start) or [[stage]] k (from where the last stage ended: ``initial="current"``)."""
        if k == 0:
            return RelaxSettings(**self.relax, start_options=self.start or None)
        stage = {key: v for key, v in self.stages[k - 1].items() if key != "name"}
        return RelaxSettings(**{**self.relax, **stage, "initial": "current"})

    def build(self):
        """The Atoms of this config's sheet (ideal and flat), calculator attached."""
        from .lattice import SheetSpec
        from .sheet import make_sheet

        s = dict(self.sheet)
        K = s.pop("K")
        return make_sheet(SheetSpec(**s), self.metric, K=K, contact=self.contact)


def load_config(path: str | Path, files: bool = True) -> RunConfig:
    """Read and validate a TOML config file (``files``: as :func:`parse_config`).

    Parameters
    ----------
    path : str or pathlib.Path
        The config file; relative paths inside it are taken from its folder.
    files : bool, optional
        Check that a ``relax.initial`` trajectory is an aseleaf trajectory of the sheet's
        atom count (default True).

    Returns
    -------
    RunConfig
        The validated config.

    Raises
    ------
    InputError
        If the file cannot be read, is not TOML, or the config has problems (all listed).
    """
    return parse_config(read_toml(path), base=Path(path).parent, files=files)


def read_toml(path: str | Path, what: str = "config") -> dict[str, Any]:
    """The tables of a TOML file; an :class:`InputError` naming the ``what`` file otherwise.

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file.
    what : str, optional
        What the file is, for the error message (default ``"config"``).

    Returns
    -------
    dict
        The parsed TOML, tables as dicts.

    Raises
    ------
    InputError
        If the file does not exist, cannot be read as text, or is not valid TOML.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"no such {what} file: {str(path)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} {str(path)!r}: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{str(path)!r} is not valid TOML: {exc}") from None


def parse_config(data: dict[str, Any], base: Path | None = None, files: bool = True
                 ) -> RunConfig:
    """Validate a config dict, listing every problem in one :class:`InputError`.

    A relative ``relax.initial`` trajectory is taken from ``base``; with ``files`` it must
    be an aseleaf trajectory of the sheet's atom count (a resumed run does not read it).
    Whether the metric is positive definite on the sheet is :func:`sheet_problems`.

    Parameters
    ----------
    data : dict
        The config's tables: [sheet], [metric], [relax], [start], [contact], [[stage]].
    base : pathlib.Path or None, optional
        Folder that a relative ``relax.initial`` or ``metric.file`` is taken from.
    files : bool, optional
        Read a ``relax.initial`` trajectory to check it (default True).

    Returns
    -------
    RunConfig
        The validated config, defaults filled in.

    Raises
    ------
    InputError
        Listing every problem found: unknown sections or keys, wrong types, an invalid
        sheet, metric, relax options, start, stages or contact.
    """
    errors: list[str] = []
    for section in sorted(set(data) - {"sheet", "metric", "relax", "start", "contact",
                                       "stage"}):
        errors.append(f"unknown section [{section}]; valid sections are [sheet], [metric], "
                      "[relax], [start], [contact], [[stage]]")
    merged: dict[str, dict[str, Any]] = {}
    for section, defaults in DEFAULTS.items():
        given = data.get(section, {})
        if not isinstance(given, dict):
            errors.append(f"[{section}] must be a table, got {given!r}")
            given = {}
        for key in sorted(set(given) - set(defaults)):
            errors.append(f"unknown key {section}.{key}; valid keys are "
                          f"{', '.join(sorted(defaults))}")
        merged[section] = {**defaults, **{k: v for k, v in given.items() if k in defaults}}
        for key, value in given.items():
            if key in defaults and not _type_ok(key, value):
                errors.append(f"{section}.{key} = {value!r} should be {_type_name(key)}")
    sheet, relax = merged["sheet"], merged["relax"]

    if not any(e.startswith("sheet.") for e in errors):
        from .lattice import SheetSpec

        spec_args = {k: v for k, v in sheet.items() if k != "K"}
        errors += [f"sheet: {p}" for p in SheetSpec.problems(_Unchecked(**spec_args))]
        if not (sheet["K"] > 0 and math.isfinite(sheet["K"])):
            errors.append(f"sheet.K = {sheet['K']!r} must be a positive number")
    errors += _relax_problems(relax)
    initial = relax["initial"]
    if isinstance(initial, str) and initial.endswith(".traj"):
        if base is not None:
            relax["initial"] = str((base / initial).resolve())
        if files:
            errors += _initial_problems(initial, relax["initial"], sheet, errors)
    stages = _stages(data.get("stage", []), relax, errors)
    if relax["free_period"] and sheet.get("period") is None:
        errors.append("relax.free_period = true needs sheet.period (an x-periodic strip)")
    metric = data.get("metric")
    if metric is None:
        errors.append("the [metric] section is required, e.g. sqrt_gxx = \"1 - y/63.66\"")
    elif not isinstance(metric, dict):
        errors.append(f"[metric] must be a table, got {metric!r}")
    else:
        from .metric import from_dict

        metric = dict(metric)
        if "file" in metric and base is not None:
            metric["file"] = str((base / metric["file"]).resolve())
        try:
            metric = from_dict(metric).todict()
        except InputError as exc:
            errors.append(f"metric: {exc}")
            metric = None
    start = data.get("start", {})
    errors += _start_problems(relax["initial"], start, sheet, metric, errors)
    contact, bad = _contact(data.get("contact"), sheet)
    errors += bad
    if len(errors) == 1:
        raise InputError(f"invalid config: {errors[0]}")
    if errors:
        raise InputError(f"invalid config, {len(errors)} problems:\n  - " + "\n  - ".join(errors))
    return RunConfig(sheet=sheet, metric=metric, relax=relax, start=dict(start), source=data,
                     contact=contact, stages=stages)


def sheet_problems(config: RunConfig) -> list[str]:
    """What building ``config``'s sheet would refuse: the metric not finite and positive
    definite at an atom or bond midpoint (the check of :meth:`RunConfig.build`, done alone).

    Parameters
    ----------
    config : RunConfig
        A validated config.

    Returns
    -------
    list of str
        The problems, each ``"metric: ..."``; empty when the sheet can be built.
    """
    from .lattice import SheetSpec, build_lattice

    try:
        build_lattice(SheetSpec(**{k: v for k, v in config.sheet.items() if k != "K"}),
                      config.metric)
    except InputError as exc:
        return [f"metric: {exc}"]
    return []


def _initial_problems(given: str, path: str, sheet: dict[str, Any],
                      errors: list[str]) -> list[str]:
    """A relax.initial trajectory: readable, written by aseleaf, as many atoms as the sheet."""
    from .io import read_leaf_frame

    try:
        frame, _ = read_leaf_frame(path)
    except InputError as exc:
        return [f"relax.initial = {given!r}: {exc}"]
    if any(e.startswith("sheet") for e in errors):
        return []
    n = sheet["nx"] * sheet["ny"] * sheet["layers"]
    if len(frame) != n:
        return [f"relax.initial = {given!r} holds {len(frame)} atoms; this sheet has {n} "
                f"({sheet['nx']} × {sheet['ny']} × {sheet['layers']})"]
    return []


def _stages(given: Any, relax: dict[str, Any], errors: list[str]) -> list[dict[str, Any]]:
    """The [[stage]] tables with [relax]'s values filled in; their problems go to ``errors``."""
    if not isinstance(given, list) or not all(isinstance(t, dict) for t in given):
        errors.append(f"stage must be an array of tables ([[stage]]), got {given!r}")
        return []
    out, names = [], set()
    for k, table in enumerate(given, start=1):
        where = f"stage {k}" + (f" ({table['name']!r})" if "name" in table else "")
        for key in sorted(set(table) - set(STAGE_KEYS)):
            errors.append(f"{where}: unknown key {key}; a [[stage]] takes "
                          f"{', '.join(STAGE_KEYS)} (the other keys are [relax]'s)")
        bad = [key for key in STAGE_KEYS if key in table and not _type_ok(key, table[key])]
        errors += [f"{where}: {key} = {table[key]!r} should be {_type_name(key)}" for key in bad]
        stage = {**{key: relax[key] for key in STAGE_KEYS if key != "name"},
                 **{key: v for key, v in table.items() if key in STAGE_KEYS and key not in bad}}
        name = stage.get("name")
        if name is not None and (not name.isidentifier() or name in names):
            errors.append(f"{where}: name {name!r} must be a new identifier (it prefixes the "
                          "keys that record the stage, e.g. deep_energy)")
        names.add(name)
        checked = {**relax, **{key: v for key, v in stage.items() if key != "name"}}
        errors += [f"{where}: {p.removeprefix('relax.')}" for p in _relax_problems(checked)
                   if any(p.startswith(f"relax.{key} ") or p.startswith(f"relax.{key}:")
                          for key in table)]
        out.append(stage)
    return out


class _Unchecked:
    """A SheetSpec-shaped object whose problems() can be listed without raising."""

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _start_problems(initial: Any, options: Any, sheet: dict[str, Any], metric: Any,
                    errors: list[str]) -> list[str]:
    """What is wrong with the start relax.initial and its [start] options for this sheet."""
    from . import starts
    from .lattice import SheetSpec

    if not isinstance(options, dict):
        return [f"[start] must be a table of the start's options, got {options!r}"]
    out = [f"start.{key}: the start's {key} is relax.{key}" for key in ("seed", "noise")
           if key in options]
    if not isinstance(initial, str) or initial not in starts.STARTS:
        if options:
            out.append(f"[start] holds options of a named start; relax.initial = {initial!r} "
                       "takes none")
        return out
    if metric is None or any(e.startswith(("sheet", "metric")) for e in errors):
        return out
    spec = SheetSpec(**{k: v for k, v in sheet.items() if k != "K"})
    opts = {k: v for k, v in options.items() if k not in ("seed", "noise")}
    return out + [f"relax.initial = {initial!r}: {p}"
                  for p in starts.problems(initial, spec, metric, opts)]


def _contact(given: Any, sheet: dict[str, Any]) -> tuple[dict[str, float] | None, list[str]]:
    """The [contact] section resolved (None when absent) and its problems."""
    from . import contact

    if given is None:
        return None, []
    if not isinstance(given, dict):
        return None, [f"[contact] must be a table of {', '.join(contact.KEYS)}, got {given!r}"]
    a = sheet["a"] if _type_ok("a", sheet.get("a")) and sheet["a"] > 0 else 1.0
    bad = contact.problems(given, float(a))
    return (None if bad else contact.resolve(given, float(a))), bad


def _relax_problems(r: dict[str, Any]) -> list[str]:
    from .optimize import registry as optimizers
    from .starts import INITIALS

    out = [f"relax.optimizer: {p}" for p in optimizers.check(r["optimizer"])]
    for key in ("fmax", "noise", "maxstep", "checkpoint_seconds"):
        v = r[key]
        if v is not None and isinstance(v, int | float) and not (math.isfinite(v) and v >= 0
                                                                and (v > 0 or key == "noise")):
            out.append(f"relax.{key} = {v!r} must be "
                       + ("a number ≥ 0" if key == "noise" else "a positive number"))
    for key, low in (("steps", 0), ("traj_interval", 1), ("checkpoint_interval", 1)):
        v = r[key]
        if isinstance(v, int) and not isinstance(v, bool) and v < low:
            out.append(f"relax.{key} = {v!r} must be ≥ {low}")
    ini = r["initial"]
    if isinstance(ini, str) and ini not in INITIALS and not ini.endswith(".traj"):
        out.append(f"relax.initial = {ini!r}; valid starts are {', '.join(INITIALS)} or a "
                   ".traj path")
    return out


def _type_ok(key: str, value: Any) -> bool:
    if value is None:  # "not set" (a saved config; TOML itself has no null)
        return key in ("period", "maxstep", "checkpoint_seconds")
    t = _TYPES[key]
    if isinstance(value, bool) and t is not bool:
        return False
    return isinstance(value, t)


def _type_name(key: str) -> str:
    t = _TYPES[key]
    names = {str: "a string", int: "an integer", bool: "true or false", (int, float): "a number"}
    return names[t]
