"""Count the public functions and classes whose docstrings lack numpydoc sections.

    python docs/docstring_sections.py [MODULE.py ...]    # default: every module of aseleaf

A public definition is a top-level function or class named in the module's ``__all__`` (or,
without one, not starting with ``_``). A function needs a Parameters section when it takes
arguments and a Returns (or Yields) section when it returns a value; a class needs a
Parameters section when its ``__init__`` (or its dataclass fields) take arguments. Prints
the definitions that lack a section, then a count per module.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _public(tree: ast.Module) -> set[str] | None:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__all__"
                                                for t in node.targets):
            try:
                return set(ast.literal_eval(node.value))
            except ValueError:  # built at import time: a re-exporting shim
                return None
    return None


def _args(fn: ast.FunctionDef) -> list[str]:
    a = fn.args
    names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
    names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
    return [n for n in names if n not in ("self", "cls")]


def _own_nodes(fn: ast.FunctionDef):
    """The nodes of ``fn``'s body, not those of functions or classes defined inside it."""
    stack = list(fn.body)
    while stack:
        node = stack.pop()
        yield node
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda,
                                 ast.ClassDef)):
            stack.extend(ast.iter_child_nodes(node))


def _returns(fn: ast.FunctionDef) -> bool:
    for node in _own_nodes(fn):
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
    return False


def _section(doc: str, *names: str) -> bool:
    lines = doc.splitlines()
    return any(line.strip() in names and k + 1 < len(lines)
               and set(lines[k + 1].strip()) == {"-"} for k, line in enumerate(lines))


def missing(path: Path) -> list[str]:
    """'name: Parameters, Returns' for each public definition of ``path`` lacking a section."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    public = _public(tree)
    out = []
    for node in tree.body:
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            continue
        if (node.name not in public) if public is not None else node.name.startswith("_"):
            continue
        doc = ast.get_docstring(node) or ""
        need = []
        if isinstance(node, ast.ClassDef):
            init = next((b for b in node.body if isinstance(b, ast.FunctionDef)
                         and b.name == "__init__"), None)
            fields = [b for b in node.body if isinstance(b, ast.AnnAssign)]
            if ((init is not None and _args(init)) or fields) and not _section(
                    doc, "Parameters", "Attributes"):
                need.append("Parameters")
        else:
            if _args(node) and not _section(doc, "Parameters"):
                need.append("Parameters")
            if _returns(node) and not _section(doc, "Returns", "Yields"):
                need.append("Returns")
        if need:
            out.append(f"{node.name}: {', '.join(need)}")
    return out


def main(argv: list[str]) -> int:
    paths = [Path(p) for p in argv] or sorted((ROOT / "aseleaf").rglob("*.py"))
    total = 0
    for path in paths:
        lacking = missing(path)
        for item in lacking:
            print(f"{path.relative_to(ROOT) if path.is_absolute() else path}: {item}")
        total += len(lacking)
    print(f"{total} public definitions lack a numpydoc section")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
