"""The package's shape: modules import downward only, and functions stay short.

The import graph counts every import, function-level ones included; a module
that imports the package (``import aseleaf``) depends on everything
``aseleaf/__init__.py`` imports.
"""

import ast
from pathlib import Path

import pytest
from scripts import load_script

import aseleaf

ROOT = Path(aseleaf.__file__).parent
#: the longest a function may be, docstring excluded; relax() has its own limit
MAX_LINES = 80
RELAX_LINES = 60


make_architecture = load_script("docs/make_architecture.py")  # the reader of the import graph
import_graph = make_architecture.import_graph


def _reaches(graph: dict[str, set[str]], a: str, b: str) -> bool:
    seen, stack = {a}, [a]
    while stack:
        for y in graph[stack.pop()]:
            if y == b:
                return True
            if y not in seen:
                seen.add(y)
                stack.append(y)
    return False


def test_no_two_modules_import_each_other():
    graph = import_graph()
    assert "aseleaf.lattice" in graph and "aseleaf.calculator" in graph["aseleaf.sheet"]
    cycles = sorted({tuple(sorted((a, b))) for a in graph for b in graph[a]
                     if _reaches(graph, b, a)})
    assert cycles == [], f"import cycles: {cycles}"


@pytest.mark.parametrize("low, high", [("aseleaf.lattice", "aseleaf.calculator"),
                                       ("aseleaf.calculator", "aseleaf.sheet"),
                                       ("aseleaf.io", "aseleaf.relax"),
                                       ("aseleaf.starts", "aseleaf.sheet"),
                                       ("aseleaf.starts", "aseleaf.relax")])
def test_layers_import_downward(low, high):
    graph = import_graph()
    assert _reaches(graph, high, low)
    assert not _reaches(graph, low, high)


def test_architecture_doc_holds_the_layers_of_the_imports():
    """docs/architecture.md's table is what docs/make_architecture.py prints for this code
    (rerun it with --write after moving an import)."""
    doc = make_architecture.DOC.read_text()
    begin, end = make_architecture.BEGIN, make_architecture.END
    assert doc.count(begin) == 1 and doc.count(end) == 1
    inside = doc.split(begin)[1].split(end)[0]
    assert inside == "\n" + make_architecture.table()


def function_lengths() -> list[tuple[int, str]]:
    """(lines without the docstring, module.function) for every function of the package."""
    out = []
    for name, p in make_architecture.modules().items():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                doc = node.body[0]
                if isinstance(doc, ast.Expr) and isinstance(getattr(doc, "value", None),
                                                            ast.Constant):
                    n -= doc.end_lineno - doc.lineno + 1
                out.append((n, f"{name}.{node.name}"))
    return sorted(out, reverse=True)


def test_functions_are_short():
    lengths = function_lengths()
    assert len(lengths) > 100
    long = [(n, f) for n, f in lengths if n > MAX_LINES]
    assert long == [], f"functions over {MAX_LINES} lines (docstrings excluded): {long}"
    assert dict((f, n) for n, f in lengths)["aseleaf.relax.relax"] <= RELAX_LINES
