"""docs/: the equation table is consistent, complete for the package's citations, and generated.

The paper's LaTeX source is not part of the repository; the table's own
consistency and the citations are checked without it, the generation only
where the source is at hand.
"""

import ast
import os
import re
from pathlib import Path

import pytest
from scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TABLE = DOCS / "equations.md"
PAGES = [ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "benchmarks" / "README.md"]
CITING = [*PAGES, *sorted((ROOT / "aseleaf").rglob("*.py")),
          *sorted((ROOT / "examples").glob("*.py")), *sorted((ROOT / "tests").glob("*.py")),
          *sorted(DOCS.glob("*.md"))]
CITING.remove(Path(__file__).resolve())  # its patterns and examples are not citations

ROW = re.compile(r"^\| \((\d+)([a-z]?)\) \| ([^|]*) \|", re.M)
BY_LABEL = re.compile(r"^\| `([^`]+)` \| \((\d+[a-z]?)\) \|$", re.M)
FIGURE = re.compile(r"^\| (\d+) \| ([^|]*) \|$", re.M)
# Eq. `a`, Eqs. `a`, `b` and `c`; and the bare Eq. VAR4 of plain-text messages
CITED = re.compile(r"\b(Eqs?|Figs?)\.[ ~]*((?:`[^`]+`(?:,\s*|\s+and\s+|\s*[–-]\s*)?)+)")
BARE = re.compile(r"\b(Eqs?|Figs?)\. ((?:[A-Za-z][A-Za-z0-9_;:-]*[A-Za-z0-9])|[A-Za-z])\b")


def section(name: str) -> str:
    text = TABLE.read_text(encoding="utf-8")
    start = text.index(f"\n## {name}\n")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def table_rows():
    return [(int(a), b, re.findall(r"`([^`]+)`", labels))
            for a, b, labels in ROW.findall(section("In order"))]


def cited_labels():
    """(kind, label, file) of every Eq./Fig. label cited in the repository's text."""
    out = set()
    for path in CITING:
        text = path.read_text(encoding="utf-8")
        for kind, names in CITED.findall(text):
            for name in re.findall(r"`([^`]+)`", names):
                out.add((kind.rstrip("s"), name, path.relative_to(ROOT).as_posix()))
        for kind, name in BARE.findall(text):
            out.add((kind.rstrip("s"), name, path.relative_to(ROOT).as_posix()))
    return out


def test_numbers_run_1_to_N_in_order_with_lettered_rows():
    rows = table_rows()
    majors = [m for m, _, _ in rows]
    assert majors == sorted(majors) and sorted(set(majors)) == list(range(1, max(majors) + 1))
    for n in set(majors):
        letters = [b for m, b, _ in rows if m == n]
        if len(letters) > 1:  # a group: its own row, then a, b, c, ...
            assert letters == [""] + [chr(ord("a") + k) for k in range(len(letters) - 1)], n
        else:
            assert letters == [""], n
    assert max(majors) == 72  # the paper's numbered equations (leaf-edge.tex)


def test_labels_are_unique_and_the_index_agrees():
    rows = table_rows()
    labels = [lab for _, _, labs in rows for lab in labs]
    assert len(labels) == len(set(labels)) and len(labels) > 50
    number = {lab: f"{m}{b}" for m, b, labs in rows for lab in labs}
    index = dict(BY_LABEL.findall(section("By label")))
    assert len(index) == len(number)
    assert index == {name: number[name] for name in index}
    # the LaTeX label column is the cited one plus its prefix
    for line in section("In order").splitlines()[4:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        cited = re.findall(r"`([^`]+)`", cells[1])
        raw = re.findall(r"`([^`]+)`", cells[2])
        assert [re.sub(r"^(eq|fig):", "", r) for r in raw] == cited, line


def test_every_cited_label_is_in_the_table():
    equations = set(dict(BY_LABEL.findall(section("By label"))))
    figures = {lab for _, labs in FIGURE.findall(section("Figures"))
               for lab in re.findall(r"`([^`]+)`", labs)}
    known = {"Eq": equations, "Fig": figures}
    cited = cited_labels()
    assert {(k, n) for k, n, _ in cited} >= {("Eq", "energy2"), ("Eq", "VAR4"), ("Eq", "G-B6"),
                                            ("Fig", "trumpet"), ("Eq", "VAR3;b")}
    missing = sorted(f"{f}: {k}. `{n}`" for k, n, f in cited if n not in known[k])
    assert not missing, "labels cited but not in docs/equations.md:\n" + "\n".join(missing)


def test_tests_and_files_named_in_the_docs_exist():
    """Every ``tests/x.py::name`` (or ``::name`` after it) in docs/*.md is a test; links resolve."""
    for md in sorted(DOCS.glob("*.md")):
        text = md.read_text(encoding="utf-8")
        current = None
        for m in re.finditer(r"(tests/test_\w+\.py)?::(\w+)|(tests/test_\w+\.py)", text):
            current = m.group(1) or m.group(3) or current
            assert current is not None and (ROOT / current).is_file(), (md.name, m.group(0))
            if m.group(2):
                assert f"def {m.group(2)}(" in (ROOT / current).read_text(encoding="utf-8"), (
                    md.name, current, m.group(2))
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
            assert (md.parent / target).exists(), (md.name, target)


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation and code marks
    dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", md.read_text(encoding="utf-8"), flags=re.S)
    return {_anchor(h) for h in re.findall(r"^#+ (.+)$", text, re.M)}


def test_links_of_the_readme_changelog_benchmarks_and_docs_resolve_to_files_and_headings():
    """Every relative link of README.md, CHANGELOG.md, benchmarks/README.md and docs/*.md
    names a file that exists and, with #anchor into a Markdown file, one of its headings."""
    assert _anchor("Figs. 5–7: the strip (Secs. X and XI)") == "figs-57-the-strip-secs-x-and-xi"
    assert _anchor("Fig. 5 `strip_comparison`") == "fig-5-strip_comparison"
    for md in [*PAGES, *sorted(DOCS.glob("*.md"))]:
        text = re.sub(r"```.*?```", "", md.read_text(encoding="utf-8"), flags=re.S)
        for target, anchor in re.findall(r"\]\(([^)#:]*)(?:#([^)]*))?\)", text):
            path = (md.parent / target).resolve() if target else md
            assert path.exists(), (md.relative_to(ROOT).as_posix(), target)
            if anchor and path.suffix == ".md":
                assert anchor in _anchors(path), (md.relative_to(ROOT).as_posix(), target,
                                                  anchor)


def test_readme_has_its_contents_and_stays_short():
    """README (issue 23): at most ~250 lines, a table of contents naming each of its
    sections, and the results, speed and history on their own pages."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 255
    sections = re.findall(r"^## (.+)$", re.sub(r"```.*?```", "", text, flags=re.S), re.M)
    contents = text[text.index("## Contents"):].split("\n## ")[0]
    listed = re.findall(r"\]\(#([^)]+)\)", contents)
    assert listed == [_anchor(s) for s in sections if s != "Contents"]
    for page in ("docs/results.md", "benchmarks/README.md", "CHANGELOG.md"):
        assert f"]({page}" in text


def _paper_source() -> Path | None:
    for candidate in (os.environ.get("ASELEAF_PAPER_TEX"),
                      ROOT.parent / "shared" / "paper" / "leaf-edge.tex"):
        if candidate and Path(candidate).is_file():
            return Path(candidate)
    return None


def _make_equations():
    return load_script("docs/make_equations.py")


def test_table_is_what_the_script_writes_from_the_paper():
    tex = _paper_source()
    if tex is None:
        pytest.skip("the paper's LaTeX source is not in the repository; set ASELEAF_PAPER_TEX "
                    "to leaf-edge.tex to compare docs/equations.md with its generator")
    made = _make_equations().render(tex.read_text(encoding="utf-8"), tex.name)
    assert made == TABLE.read_text(encoding="utf-8")


def test_generator_counting_rules():
    """The rules of docs/equations.md on small sources (no paper needed)."""
    count = _make_equations().count

    def numbers(body):
        doc = "\\begin{document}\n" + body + "\n\\end{document}"
        return [(e.number, e.labels) for e in count(doc).equations]

    assert numbers(r"\begin{equation}a\label{x}\end{equation}\[b\]"
                   r"\begin{equation*}c\end{equation*}") == [("1", ["x"])]
    # eqnarray numbers a trailing empty row, align drops it; \nonumber and \notag skip a row
    assert numbers(r"\begin{eqnarray}a\\b\nonumber\\c\label{c}\\\end{eqnarray}") == [
        ("1", []), ("2", ["c"]), ("3", [])]
    assert numbers(r"\begin{align}a\\b\notag\\c\label{c}\\\end{align}") == [
        ("1", []), ("2", ["c"])]
    # \\ inside a nested environment or braces does not end a row; a label in a pmatrix does
    assert numbers(r"\begin{eqnarray}\begin{pmatrix}a\\b\label{p}\end{pmatrix}\\"
                   r"\mbox{x\\y}c\end{eqnarray}") == [("1", ["p"]), ("2", [])]
    # subequations: N for the group, Na, Nb, ... inside; comments are removed
    assert numbers("\\begin{subequations}\\begin{equation}a\\end{equation}"
                   "\\begin{eqnarray}b\\\\c\\label{cc}\\end{eqnarray}\\label{g}"
                   "\\end{subequations}\\begin{equation}d % \\label{no}\n\\end{equation}") == [
        ("1", ["g"]), ("1a", []), ("1b", []), ("1c", ["cc"]), ("2", [])]
    for unsupported in (r"\appendix", r"\def\m{\begin{equation}x\end{equation}}",
                        r"\begin{eqnarray}a\nonumber\label{q}\end{eqnarray}"):
        with pytest.raises(SystemExit):
            numbers(unsupported)


def _warns_deprecated(path: Path) -> bool:
    """The module warns DeprecationWarning when imported (a top-level warnings.warn)."""
    return any(isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)
               and "DeprecationWarning" in ast.unparse(node.value)
               for node in ast.parse(path.read_text(encoding="utf-8")).body)


def test_api_reference_lists_every_public_module():
    """docs/api/index.rst has a page for every public module (not the deprecated shims)."""
    listed = set(re.findall(r"^   (aseleaf(?:\.\w+)+)$", (DOCS / "api" / "index.rst").read_text(
        encoding="utf-8"), re.M))
    package = ROOT / "aseleaf"
    public = set()
    for path in package.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if any(p.startswith("_") for p in parts[1:] if p != "__init__"):
            continue
        if _warns_deprecated(path):
            continue  # a moved module's shim
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        if name != "aseleaf":
            public.add(name)
    assert public - listed == set(), "modules missing from docs/api/index.rst"
    assert listed - public == set(), "docs/api/index.rst lists modules that are not public"


def test_every_public_function_and_class_has_its_numpydoc_sections():
    """docs/docstring_sections.py: a public definition that takes arguments has a Parameters
    section, one that returns a value a Returns section (issue 23: none lacks one)."""
    mod = load_script("docs/docstring_sections.py")
    lacking = {str(p.relative_to(ROOT)): mod.missing(p)
               for p in sorted((ROOT / "aseleaf").rglob("*.py"))}
    assert {k: v for k, v in lacking.items() if v} == {}
