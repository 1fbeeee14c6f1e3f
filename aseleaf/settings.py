"""How a sheet is relaxed, in one object: :class:`RelaxSettings`, the one source of the defaults.

:func:`aseleaf.relax` takes a RelaxSettings (``settings=``) and any of its
fields as keywords, which override it; a TOML config's [relax] table and each
[[stage]] are read into one (:meth:`aseleaf.config.RunConfig.stage_settings`).
The defaults are written here and nowhere else: a config differs only in its
start, ``initial = "flat"``, because a config builds a new sheet, where
:func:`aseleaf.relax` is given one whose shape it keeps (``"current"``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from .errors import InputError

__all__ = ["RelaxSettings", "SETTING", "resolve"]


@dataclass(frozen=True)
class RelaxSettings:
    """How to relax a sheet (the parameters of :func:`aseleaf.relax`).

    Parameters
    ----------
    optimizer : str
        A name of :data:`aseleaf.optimize.registry.OPTIMIZERS`.
    fmax, steps : float, int
        Stop when every force is below ``fmax`` (𝒦a²) or after ``steps`` steps.
    free_period : bool
        Relax the period λ = cell[0, 0] too (x-periodic strips).
    initial : str
        ``"current"`` or a start of :mod:`aseleaf.starts` (or, in :func:`aseleaf.relax`,
        an Atoms or trajectory path), with ``seed``, ``noise`` (units of a) and
        ``start_options`` (the start's own options, e.g. ``{"modes": [[6, 1.0, 12.0]]}``).
    maxstep : float or None
        The optimizer's largest step (None: its own default).
    traj_interval, checkpoint_interval, checkpoint_seconds
        A trajectory frame every ``traj_interval`` steps; a checkpoint every
        ``checkpoint_interval`` steps or ``checkpoint_seconds`` seconds.
    escape : bool
        Once converged, step off saddles along the negative mode and relax again.
    """

    optimizer: str = "LeafLBFGS"
    fmax: float = 1e-4
    steps: int = 100_000
    free_period: bool = False
    initial: str = "current"
    seed: int | None = 0
    noise: float = 1e-3
    start_options: dict[str, Any] | None = None
    maxstep: float | None = None
    traj_interval: int = 100
    checkpoint_interval: int = 500
    checkpoint_seconds: float | None = 300.0
    escape: bool = False

    def todict(self) -> dict[str, Any]:
        return asdict(self)

    def replace(self, **changes: Any) -> RelaxSettings:
        """A copy with ``changes``; an :class:`InputError` naming an unknown field."""
        unknown = sorted(set(changes) - set(names()))
        if unknown:
            raise InputError(f"unknown relax setting {unknown[0]!r}; the settings are "
                             f"{', '.join(names())}")
        return replace(self, **changes)


class _Setting:
    """The default of a :func:`aseleaf.relax` keyword: the value in its settings."""

    def __repr__(self) -> str:
        return "<from settings>"


#: the default of every keyword of :func:`aseleaf.relax` that is a field of RelaxSettings
SETTING: Any = _Setting()


def names() -> tuple[str, ...]:
    """The fields of :class:`RelaxSettings`, in order."""
    return tuple(f.name for f in fields(RelaxSettings))


def resolve(settings: RelaxSettings | None, **given: Any) -> RelaxSettings:
    """``settings`` (default: RelaxSettings()) with the keywords not left at :data:`SETTING`.

    Parameters
    ----------
    settings : RelaxSettings or None
        The base settings; None: ``RelaxSettings()``, the defaults.
    **given
        Fields of :class:`RelaxSettings`; those equal to :data:`SETTING` (not given) are
        left as in ``settings``.

    Returns
    -------
    RelaxSettings
        A copy of the base settings with the given fields replaced.

    Raises
    ------
    InputError
        If ``settings`` is not a RelaxSettings, or a keyword is not one of its fields.

    Examples
    --------
    >>> from aseleaf.settings import SETTING, resolve
    >>> resolve(None, fmax=0.01, steps=SETTING).fmax
    0.01
    """
    base = RelaxSettings() if settings is None else settings
    if not isinstance(base, RelaxSettings):
        raise InputError(f"settings must be a RelaxSettings, got {settings!r}")
    return base.replace(**{k: v for k, v in given.items() if v is not SETTING})
