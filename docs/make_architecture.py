"""Write the layer table of docs/architecture.md from the package's imports.

    python docs/make_architecture.py            # print the table
    python docs/make_architecture.py --write    # replace it in docs/architecture.md

A module's layer is 0 when it imports no other module of the package and
otherwise one more than the highest layer it imports, counting every import
(function-level ones too), as ``tests/test_architecture.py`` does; that test
also checks that docs/architecture.md holds this table as printed here, so the
document cannot drift from the code. The package's ``__init__`` (lazy public
names) and ``__main__`` are left out.
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "aseleaf"
DOC = Path(__file__).resolve().parent / "architecture.md"
BEGIN, END = "<!-- layers: begin (docs/make_architecture.py) -->", "<!-- layers: end -->"


def modules() -> dict[str, Path]:
    """Dotted name -> source file, for every module of the package."""
    out = {}
    for p in sorted(ROOT.rglob("*.py")):
        parts = p.relative_to(ROOT.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (anywhere in its source)."""
    mods = modules()
    graph = {}
    for name, p in mods.items():
        pkg = name if p.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                subs = [f"{mod}.{a.name}" for a in node.names if f"{mod}.{a.name}" in mods]
                deps.update(subs or ([mod] if mod in mods else []))
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name in mods)
        deps.discard(name)
        graph[name] = deps
    return graph


def layers(graph: dict[str, set[str]]) -> dict[str, int]:
    """module -> its layer (the graph has no cycles: tests/test_architecture.py)."""
    skip = {"aseleaf", "aseleaf.__main__"}
    out: dict[str, int] = {}

    def layer(m: str) -> int:
        if m not in out:
            out[m] = 1 + max((layer(d) for d in graph[m] if d not in skip), default=-1)
        return out[m]

    for m in graph:
        if m not in skip:
            layer(m)
    return out


def summary(path: Path) -> str:
    """The first line of a module's docstring, without its trailing period, as Markdown:
    Sphinx roles and double backquotes become code, table pipes are escaped."""
    doc = (ast.get_docstring(ast.parse(path.read_text())) or "").strip()
    line = doc.splitlines()[0].rstrip(".") if doc else ""
    line = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", line).replace("``", "`")
    return line.replace("|", "\\|")


def table() -> str:
    """The markdown table: layer, module, what it is, what it imports."""
    graph, mods = import_graph(), modules()
    level = layers(graph)
    rows = ["| layer | module | what it is | imports |", "|---|---|---|---|"]
    for m in sorted(level, key=lambda m: (level[m], m)):
        short = m.removeprefix("aseleaf.")
        deps = ", ".join(sorted(d.removeprefix("aseleaf.") for d in graph[m] if d in level))
        rows.append(f"| {level[m]} | `{short}` | {summary(mods[m])} | {deps} |")
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help=f"replace the table in {DOC}")
    args = p.parse_args(argv)
    text = table()
    if not args.write:
        print(text, end="")
        return 0
    doc = DOC.read_text()
    head, _, rest = doc.partition(BEGIN)
    _, _, tail = rest.partition(END)
    tmp = DOC.with_suffix(".md.tmp")
    tmp.write_text(f"{head}{BEGIN}\n{text}{END}{tail}")
    tmp.replace(DOC)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
