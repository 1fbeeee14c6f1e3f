"""Write docs/equations.md: the equation numbers of the paper, from its LaTeX source.

    python docs/make_equations.py leaf-edge.tex > docs/equations.md
    python docs/make_equations.py leaf-edge.tex -o docs/equations.md

The source is read as text, in order, and the numbers are counted the way
LaTeX (revtex4 with amsmath) counts them; nothing is evaluated or run. The
rules are in ``RULES`` below, and they are printed into the table's header.
Constructs the rules do not cover (\\appendix, \\numberwithin, a numbered
environment inside a macro definition, a \\label on an unnumbered row) stop
the script with a message rather than give wrong numbers.
"""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

REFERENCE = ('M. Marder, "The Shape of the Edge of a Leaf", *Foundations of Physics* '
             "**33**, 1743–1768 (2003)")

#: one number for the whole environment
SINGLE = {"equation", "multline"}
#: one number per row (rows end at a top-level \\)
ROWS = {"eqnarray", "align", "gather", "flalign", "alignat"}
#: display environments without numbers (starred forms are added below)
UNNUMBERED = {"displaymath", "math"}
FLOATS = {"figure", "figure*", "table", "table*"}

RULES = """\
How the numbers were counted, in the order of the source (after comments are
removed, from `\\begin{document}` on):

1. `equation` and `multline` take one number each; their starred forms, `\\[ \\]`
   and `$$ $$` take none.
2. `eqnarray`, `align`, `gather`, `flalign` and `alignat` take one number per
   row. Rows end at a `\\\\` of the environment itself: a `\\\\` inside a nested
   environment (`array`, `pmatrix`, `split`, ...) or inside braces does not
   end a row, and `\\noalign{...}` is not a row. A row with `\\nonumber` or
   `\\notag` takes no number; `\\tag{x}` prints x and does not advance the count.
   A `\\\\` right before `\\end{eqnarray}` leaves an empty last row, which LaTeX
   numbers; the amsmath environments drop it.
3. `subequations` takes one number N; the equations and rows inside it are
   numbered Na, Nb, Nc, ... A `\\label` inside `subequations` but outside any
   equation or row names N itself (a *group* below).
4. A `\\label` names the number of the row or equation it stands in, wherever in
   that row it stands (also inside a nested `pmatrix`).
5. Equations are numbered 1, 2, 3, ... through the whole paper (revtex4 does
   not restart them by section); sections are I, II, III, ... (`\\section*`
   takes none); figures are numbered in the order of their `\\caption`s.

These are the numbers LaTeX prints for this source. They were not checked
against the printed journal pages, which the publisher typeset itself."""


# --------------------------------------------------------------------------- reading


def strip_comments(text: str) -> str:
    """Remove every % comment (a % preceded by an even number of backslashes)."""
    out = []
    for line in text.split("\n"):
        for m in re.finditer("%", line):
            k = m.start()
            n_bs = len(line[:k]) - len(line[:k].rstrip("\\"))
            if n_bs % 2 == 0:
                line = line[:k]
                break
        out.append(line)
    return "\n".join(out)


TOKEN = re.compile(
    r"(?P<begin>\\begin\s*\{(?P<benv>[^}]*)\})"
    r"|(?P<end>\\end\s*\{(?P<eenv>[^}]*)\})"
    r"|(?P<newline>\\\\\*?(?:\s*\[[^\]]*\])?)"
    r"|(?P<label>\\label\s*\{(?P<lab>[^}]*)\})"
    r"|(?P<nonumber>\\(?:nonumber|notag)(?![A-Za-z]))"
    r"|(?P<tag>\\tag\*?\s*\{(?P<tagtext>[^}]*)\})"
    r"|(?P<section>\\section(?P<star>\*?)\s*(?:\[[^\]]*\])?\s*\{)"
    r"|(?P<caption>\\caption(?![A-Za-z]))"
    r"|(?P<setcounter>\\setcounter\s*\{equation\}\s*\{(?P<value>\d+)\})"
    r"|(?P<unsupported>\\(?:appendix|numberwithin)(?![A-Za-z]))"
    r"|(?P<define>\\(?:def|gdef|edef|xdef)\s*\\[A-Za-z@]+[^{]*\{"
    r"|\\(?:re)?newcommand\*?\s*\{?\\[A-Za-z@]+\}?\s*(?:\[\d\])?\s*(?:\[[^\]]*\])?\s*\{)"
    r"|(?P<escaped>\\[{}])"
    r"|(?P<lbrace>\{)"
    r"|(?P<rbrace>\})"
)


def balanced(text: str, start: int) -> int:
    """Index just after the } that closes the { ending at ``start`` − 1."""
    depth, k = 1, start
    while depth:
        if k >= len(text):
            raise SystemExit(f"unbalanced braces after offset {start}")
        c = text[k]
        if c == "\\":
            k += 2
            continue
        depth += {"{": 1, "}": -1}.get(c, 0)
        k += 1
    return k


def roman(n: int) -> str:
    vals = [(10, "X"), (9, "IX"), (5, "V"), (4, "IV"), (1, "I")]
    out = ""
    for v, s in vals:
        while n >= v:
            out, n = out + s, n - v
    return out


# --------------------------------------------------------------------------- counting


@dataclass
class Entry:
    """One printed number: an equation, a row, or a subequations group."""

    number: str
    major: int
    minor: str
    labels: list[str] = field(default_factory=list)
    section: str = "—"
    env: str = ""
    group: bool = False
    block: tuple[str, str] | None = None  # first and last number of a multi-row block


@dataclass
class Paper:
    equations: list[Entry]
    figures: list[tuple[int, list[str]]]
    sections: list[tuple[str, str]]


def _is_display(env: str) -> bool:
    return env in SINGLE | ROWS or env.rstrip("*") in SINGLE | ROWS | UNNUMBERED


def count(text: str) -> Paper:
    text = strip_comments(text)
    start = text.find("\\begin{document}")
    text = text[start:] if start >= 0 else text
    counter = 0
    entries: list[Entry] = []
    figures: list[tuple[int, list[str]]] = []
    sections: list[tuple[str, str]] = []
    section = "—"
    n_fig = 0
    stack: list[dict] = []        # open environments
    sub: dict | None = None       # open subequations: parent number, inner count, its entry
    disp: dict | None = None      # open display environment and its current row
    depth = 0
    pos = 0

    def finish_row(end: int, last: bool, next_start: int) -> None:
        nonlocal counter
        row = disp["row"]
        body = re.sub(r"\\label\s*\{[^}]*\}|\\nonumber|\\notag|\s", "", text[row["start"]:end])
        env = disp["env"]
        if env.endswith("*") or env in UNNUMBERED:
            numbered = row["tag"] is not None
        else:
            numbered = not row["nonumber"]
        if last and not body and disp["rows"] and env != "eqnarray":
            numbered = False  # amsmath drops an empty last row
        if not numbered:
            if row["labels"]:
                raise SystemExit(f"\\label{{{row['labels'][0]}}} is on an unnumbered row; "
                                 "its number is not defined by these rules")
        else:
            if row["tag"] is not None:
                number, major, minor = row["tag"], 0, ""
            elif sub is not None:
                sub["inner"] += 1
                minor = "abcdefghijklmnopqrstuvwxyz"[sub["inner"] - 1]
                number, major = f"{sub['parent']}{minor}", sub["parent"]
            else:
                counter += 1
                number, major, minor = str(counter), counter, ""
            entries.append(Entry(number, major, minor, list(row["labels"]), section, env))
            disp["numbers"].append(entries[-1])
        disp["rows"] += 1
        disp["row"] = _new_row(next_start)

    for m in TOKEN.finditer(text):
        if m.start() < pos:
            continue
        pos = m.end()
        kind = next(k for k in ("begin", "end", "newline", "label", "nonumber", "tag",
                                "section", "caption", "setcounter", "unsupported", "define",
                                "escaped", "lbrace", "rbrace") if m.group(k) is not None)
        if kind == "define":
            close = balanced(text, m.end())
            body = text[m.end():close]
            if re.search(r"\\begin\s*\{(" + "|".join(sorted(SINGLE | ROWS)) + r"|subequations)",
                         body):
                raise SystemExit(f"a numbered environment inside {m.group(0)!r}...: macro "
                                 "bodies are not expanded by these rules")
            pos = close
        elif kind == "unsupported":
            raise SystemExit(f"{m.group(0)} changes the numbering; not covered by these rules")
        elif kind == "setcounter":
            counter = int(m.group("value"))
        elif kind == "escaped":
            pass
        elif kind == "lbrace":
            depth += 1
        elif kind == "rbrace":
            depth -= 1
        elif kind == "section":
            close = balanced(text, m.end())
            title = " ".join(text[m.end():close - 1].split())
            if not m.group("star"):
                section = roman(len(sections) + 1)
                sections.append((section, title.replace("--", "–")))
            pos = close
        elif kind == "caption":
            float_ = next((s for s in reversed(stack) if s["env"] in FLOATS), None)
            if float_ is not None and float_["env"].startswith("figure"):
                n_fig += 1
                figures.append((n_fig, []))
                float_["figure"] = n_fig
        elif kind == "begin":
            env = m.group("benv").strip()
            if env == "document":
                continue
            if disp is not None:
                stack.append({"env": env, "depth": depth, "nested": True})
                continue
            item = {"env": env, "depth": depth, "nested": False}
            stack.append(item)
            if env == "subequations":
                if sub is not None:
                    raise SystemExit("nested subequations are not covered by these rules")
                counter += 1
                group = Entry(str(counter), counter, "", [], section, env, group=True)
                entries.append(group)
                sub = {"parent": counter, "inner": 0, "entry": group}
            elif _is_display(env):
                disp = {"env": env, "depth": depth, "row": _new_row(m.end()), "rows": 0,
                        "numbers": []}
        elif kind == "end":
            env = m.group("eenv").strip()
            if env == "document":
                break
            if not stack or stack[-1]["env"] != env:
                raise SystemExit(f"\\end{{{env}}} does not close "
                                 f"{stack[-1]['env'] if stack else 'anything'}")
            item = stack.pop()
            if item["nested"]:
                continue
            if disp is not None and env == disp["env"]:
                finish_row(m.start(), last=True, next_start=m.end())
                nums = disp["numbers"]
                if len(nums) > 1:
                    for e in nums:
                        e.block = (nums[0].number, nums[-1].number)
                disp = None
            elif env == "subequations":
                if sub["inner"] == 0:
                    raise SystemExit("an empty subequations group")
                sub = None
        elif kind == "newline":
            if disp is not None and not stack[-1]["nested"] and depth == disp["depth"]:
                if disp["env"].rstrip("*") in ROWS:
                    finish_row(m.start(), last=False, next_start=m.end())
        elif kind == "nonumber":
            if disp is not None:
                disp["row"]["nonumber"] = True
        elif kind == "tag":
            if disp is not None:
                disp["row"]["tag"] = m.group("tagtext").strip()
        elif kind == "label":
            name = m.group("lab").strip()
            if disp is not None:
                disp["row"]["labels"].append(name)
            elif sub is not None:
                sub["entry"].labels.append(name)
            else:
                fig = next((s["figure"] for s in reversed(stack) if "figure" in s), None)
                if fig is not None:
                    figures[fig - 1][1].append(name)
    if stack or disp is not None or sub is not None:
        raise SystemExit(f"the source ends inside {stack[-1]['env'] if stack else 'math'}")
    return Paper(entries, figures, sections)


def _new_row(start: int) -> dict:
    return {"start": start, "labels": [], "nonumber": False, "tag": None}


# --------------------------------------------------------------------------- writing


def short(label: str) -> str:
    """The name the package cites: the label without its ``eq:`` or ``fig:`` prefix."""
    return re.sub(r"^(eq|fig):", "", label)


def _marks(e: Entry, groups: dict[int, Entry]) -> str:
    if e.group:
        return "group of the rows below"
    if e.minor:
        parent = groups[e.major]
        if parent.labels:
            return f"row {e.minor} of group ({e.major}) `{short(parent.labels[0])}`"
        return f"row {e.minor} of group ({e.major}), which has no label"
    if e.block is not None:
        return f"one row of ({e.block[0]})–({e.block[1]})"
    return "equation"


def render(tex: str, source_name: str = "leaf-edge.tex") -> str:
    paper = count(tex)
    eqs = paper.equations
    groups = {e.major: e for e in eqs if e.group}
    labels = [lab for e in eqs for lab in e.labels]
    dup = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dup:
        raise SystemExit(f"labels used twice: {', '.join(dup)}")
    n_major = max(e.major for e in eqs)
    lines = [
        "# Equation numbers of the paper",
        "",
        f"{REFERENCE}.",
        "",
        "The package cites the paper's equations by their LaTeX labels, without the",
        "`eq:` prefix (Eq. `VAR4` is `\\label{eq:VAR4}`). This table gives the number",
        f"each label has in the paper: {n_major} numbered equations, "
        f"{len(eqs) - len(groups)} numbers in all",
        f"with the lettered rows, {len(labels)} labels. Generated by",
        f"`python docs/make_equations.py {source_name}`; do not edit by hand.",
        "",
        "## Rules",
        "",
        RULES,
        "",
        "Three traps, all visible below: a label on one row names that row only",
        "(`alpha` is the ψ̇ row of a pair, `uform2` the last of four rows, `uderivs;a`",
        "the third row of its group); the rows `VAR3;a`–`VAR3;e` belong to the group",
        "`VAR4`, not to `VAR3`; and labels without a prefix (`CONSTRAINT1`, `PHIDEF`)",
        "are equation labels too.",
        "",
        "## In order",
        "",
        "| Eq. | label (as cited) | LaTeX label | marks | Sec. |",
        "|---|---|---|---|---|",
    ]
    for e in eqs:
        cited = ", ".join(f"`{short(lab)}`" for lab in e.labels)
        raw = ", ".join(f"`{lab}`" for lab in e.labels)
        lines.append(f"| ({e.number}) | {cited} | {raw} | {_marks(e, groups)} | {e.section} |")
    lines += ["", "## By label", "", "| label (as cited) | Eq. |", "|---|---|"]
    by_label = sorted(((short(lab), e.number) for e in eqs for lab in e.labels),
                      key=lambda t: t[0].lower())
    lines += [f"| `{name}` | ({number}) |" for name, number in by_label]
    lines += ["", "## Figures", "", "| Fig. | label (as cited) |", "|---|---|"]
    lines += [f"| {n} | {', '.join(f'`{short(lab)}`' for lab in labs)} |"
              for n, labs in paper.figures]
    lines += ["", "## Sections", "", "| Sec. | title |", "|---|---|"]
    lines += [f"| {num} | {title} |" for num, title in paper.sections]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tex", type=Path, help="the paper's LaTeX source (leaf-edge.tex)")
    ap.add_argument("-o", "--out", type=Path, help="write here instead of standard output")
    args = ap.parse_args(argv)
    try:
        tex = args.tex.read_text(encoding="utf-8")
    except OSError as exc:
        print(f"make_equations: cannot read {str(args.tex)!r}: {exc.strerror}", file=sys.stderr)
        return 2
    out = render(tex, args.tex.name)
    if args.out is None:
        sys.stdout.write(out)
    else:
        args.out.write_text(out, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
