"""Load a script that is not in a package (docs/*.py, examples/*.py) as a module, for tests."""

import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def load_script(path: str | Path, name: str | None = None):
    """The module of the script at ``path`` (relative to the repository root or absolute),
    registered in sys.modules under ``name`` (default: its stem), as dataclasses need."""
    path = ROOT / path
    name = name or path.stem
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
