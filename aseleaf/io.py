"""Files: read trajectory frames (and the live sheet of one) with clear errors, write results
atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from ase import Atoms

from .calculator import LeafCalculator
from .errors import InputError

__all__ = ["load", "read_leaf_frame", "read_frames", "write_json_atomic", "AtomicPath", "jsonable"]


def read_frames(path: str | Path, index: int | slice = -1):
    """Frames of an ASE trajectory (an Atoms for an int ``index``, a list for a slice) and
    the number of frames in the file, with a clear error for a missing or corrupt file."""
    from ase.io.trajectory import Trajectory

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such trajectory file: {str(path)!r}")
    try:
        with Trajectory(str(path), "r") as traj:
            n = len(traj)
            if n == 0:
                raise InputError(f"{str(path)!r} holds no frames")
            frames = traj[index]
            # a slice is a lazy view of the file, closed on return: read its frames now
            return (list(frames) if isinstance(index, slice) else frames), n
    except InputError:
        raise
    except (IndexError, TypeError) as exc:
        raise InputError(f"{str(path)!r}: frame {index!r} is not there ({exc})") from None
    except Exception as exc:  # ulm raises many kinds for a truncated or foreign file
        raise InputError(f"{str(path)!r} is not a readable ASE trajectory "
                         f"({type(exc).__name__}: {exc})") from None


class AtomicPath:
    """Context manager yielding a temporary path beside ``path``; renamed onto it on success."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __enter__(self) -> Path:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".part",
                                   dir=self.path.parent)
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        self.tmp = Path(tmp)
        return self.tmp

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            os.replace(self.tmp, self.path)
        else:
            self.tmp.unlink(missing_ok=True)
        return False


def write_json_atomic(path: str | Path, data: dict[str, Any]) -> None:
    """Write ``data`` as JSON to ``path`` through a temporary file and a rename."""
    with AtomicPath(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=jsonable) + "\n")


def jsonable(x):
    """``json.dumps(default=jsonable)``: NumPy scalars and arrays, and paths, as JSON."""
    import numpy as np

    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, Path):
        return str(x)
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")


def read_leaf_frame(path: str | Path, index: int = -1) -> tuple[Atoms, dict[str, Any]]:
    """Frame ``index`` of a trajectory written by aseleaf, as read, and its LeafCalculator's
    parameters (sheet, metric, K, contact); an :class:`InputError` for a missing, corrupt or
    foreign file. No sheet is built: :func:`load` does that."""
    atoms, _ = read_frames(path, index)
    calc = atoms.calc
    params = getattr(calc, "parameters", None) or {}
    if getattr(calc, "name", None) != "leafcalculator" or not {"sheet", "metric"} <= set(params):
        raise InputError(f"{str(path)!r} was not written by aseleaf: its frames carry no "
                         "LeafCalculator sheet and metric")
    return atoms, params


def load(path: str | Path, index: int = -1) -> Atoms:
    """Frame ``index`` of a trajectory written by aseleaf, with its LeafCalculator rebuilt.

    Parameters
    ----------
    path : str or Path
        An ASE trajectory whose frames carry the LeafCalculator's parameters
        (sheet and metric): any frame written with the calculator attached,
        by :func:`aseleaf.relax` or by plain ``ase.io.write``.
    index : int
        The frame (default the last).

    Returns
    -------
    ase.Atoms
        The frame with a live :class:`~aseleaf.calculator.LeafCalculator`
        (``ase.io.read`` gives a SinglePointCalculator, which cannot evaluate
        a moved sheet), ready to relax further or evaluate; its self-contact
        term, if the frame was written with one, restored.

    Raises
    ------
    InputError
        For a missing, corrupt or foreign file, or a frame whose atom count
        does not match its sheet.
    """
    atoms, params = read_leaf_frame(path, index)
    contact = params.get("contact")
    new = LeafCalculator(sheet=dict(params["sheet"]), metric=dict(params["metric"]),
                         K=params.get("K", 1.0), contact=None if contact is None else
                         dict(contact))
    if len(atoms) != len(new.lattice.material_i3):
        raise InputError(f"{str(path)!r}: {len(atoms)} atoms do not match its sheet "
                         f"({len(new.lattice.material_i3)} atoms)")
    atoms.calc = new
    if "material" not in atoms.arrays:
        atoms.set_array("material", new.lattice.material_i3)
    return atoms
