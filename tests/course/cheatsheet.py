"""The course's cheat-sheet (``docs/course/cheatsheet.md``), generated so that it cannot drift.

What it is made of, and from where:

* the **precedence table** — :data:`semantics.operators.OPERATORS`;
* the **suffixes** of inline terms — :data:`semantics.inline.SUFFIXES`;
* the **laws** — the findings table of the law tests (the docstring of
  ``tests/laws/test_algebraic_laws.py``), each cell **recomputed** here with the law tests'
  own law builders and views (``tests/laws/law_support.py``) on every combination of
  controller behaviours for single-name operands: a cell the table says ``holds`` must hold
  on all of them, a ``FAILS`` cell must fail on one, whose distinguishing trace the sheet
  prints. A table and a semantics that disagree stop the generator
  (:class:`CheatsheetError`).

``python -m tests.course.cheatsheet`` writes the file; ``--check`` exits 1 when the
committed file differs from what would be generated (``tests/course/test_cheatsheet.py``
does the same).
"""

from __future__ import annotations

import itertools
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import tests.laws.test_algebraic_laws as laws
from dcaverify.minimise import Equivalence, equivalent
from semantics.inline import SUFFIXES
from semantics.operators import OPERATORS, Assoc
from tests.laws.law_support import VIEWS, Behaviour, lts_of, view

__all__ = ["CheatsheetError", "LawRow", "generate", "law_rows", "main"]

TARGET = Path(__file__).resolve().parents[2] / "docs" / "course" / "cheatsheet.md"

Law = Callable[..., tuple[str, str]]

T = Behaviour("terminates")
F = Behaviour("terminates", may_fail=True)
MT = Behaviour("may terminate")
MTF = Behaviour("may terminate", may_fail=True)
RF = Behaviour("runs forever")
ALL2 = (T, F, MT, MTF, RF)
ALL3 = (T, F, RF)

#: Each row of the law tests' table: its law builder, its arity, the behaviours its operands
#: take (``first``: those of the first operand, when they differ).
_LAWS: dict[str, tuple[Law, int, tuple[Behaviour, ...], tuple[Behaviour, ...] | None]] = {
    "(P,Q),R = P,(Q,R)": (laws.assoc(","), 3, ALL3, None),
    "(P;Q);R = P;(Q;R)": (laws.assoc(";"), 3, ALL3, None),
    "(P:Q):R = P:(Q:R)": (laws.assoc(":"), 3, ALL3, None),
    "P:;Q = P:(Q;(P:;Q))": (laws.unfold, 2, ALL2, None),
    "P;Q = P:Q, no fails": (laws.seq_cond, 2, (T, MT, RF), None),
    "P,Q = Q,P": (laws.par, 2, ALL2, None),
    "P#Q = Q#P": (laws.dis, 2, ALL2, None),
    "(P#Q)#R = P#(Q#R)": (laws.assoc("#"), 3, ALL3, None),
    "P;Q = P:Q, P may fail": (laws.seq_cond, 2, ALL2, (F, MTF)),
}

_BEHAVIOUR_SUFFIX = {"terminates": "", "may terminate": "?", "runs forever": "~"}


class CheatsheetError(Exception):
    """The law tests' table and the semantics disagree (or the table changed shape)."""


@dataclass(frozen=True)
class Cell:
    verdict: str  # as the table writes it: "holds", "FAILS", "holds (*)"
    counterexample: str | None = None


@dataclass(frozen=True)
class LawRow:
    law: str
    cells: tuple[Cell, ...]  # one per view of VIEWS


def _table() -> tuple[list[tuple[str, list[str]]], str]:
    """The findings table of the law tests' docstring, and the notes after it."""
    doc = laws.__doc__ or ""
    lines = doc.splitlines()
    rules = [i for i, line in enumerate(lines) if re.fullmatch(r"=+( +=+)+", line.strip())]
    if len(rules) != 3:
        raise CheatsheetError("the law tests' docstring no longer has one findings table")
    header = lines[rules[0] + 1].split()
    if header != ["law", *VIEWS]:
        raise CheatsheetError(f"unexpected columns in the law table: {header}")
    # Column starts from the rule line: each cell is the text under its run of '='.
    starts = [m.start() for m in re.finditer(r"=+", lines[rules[0]])]
    rows = []
    for line in lines[rules[1] + 1 : rules[2]]:
        cells = [line[a:b].strip() for a, b in zip(starts, [*starts[1:], len(line) + 1], strict=True)]
        rows.append((cells[0], cells[1:]))
    notes = "\n".join(lines[rules[2] + 1 :]).strip()
    return rows, notes


def _written(term: str, beh: dict[str, Behaviour]) -> str:
    """``term`` as an inline term, each name with the suffix of its behaviour."""
    def suffixed(m: re.Match[str]) -> str:
        b = beh[m.group(0)]
        return m.group(0) + _BEHAVIOUR_SUFFIX[b.termination] + ("!" if b.may_fail else "")

    return re.sub(r"[a-h]", suffixed, term)


@cache
def _lts(term: str, beh: tuple[tuple[str, Behaviour], ...]):  # type: ignore[no-untyped-def]
    return lts_of(term, dict(beh))


def _relative(label: str) -> str:
    return label.replace("(main.", "(")


def _compute(law: str) -> list[tuple[bool, str | None]]:
    """Per view: whether the law held on every sample, else a counterexample."""
    build, arity, each, first = _LAWS[law]
    names = list("abc"[:arity])
    verdicts: list[tuple[bool, str | None]] = [(True, None)] * len(VIEWS)
    for combo in itertools.product(first or each, *([each] * (arity - 1))):
        beh = dict(zip(names, combo, strict=True))
        lhs, rhs = build(*names)
        key = tuple(sorted(beh.items(), key=lambda kv: kv[0]))
        la, lb = _lts(lhs, key), _lts(rhs, key)
        for i, v in enumerate(VIEWS):
            if not verdicts[i][0]:
                continue
            r = equivalent(view(la, v), view(lb, v), Equivalence.BRANCHING)
            if not r.equivalent:
                trace = ", ".join(_relative(x) for x in r.trace or [])
                verdicts[i] = (False, f"`{_written(lhs, beh)}` vs `{_written(rhs, beh)}`: {trace}")
    return verdicts


def law_rows() -> tuple[list[LawRow], str]:
    """Every row of the law table, each cell checked against the semantics; and the notes."""
    rows, notes = _table()
    out = []
    for law, cells in rows:
        if law not in _LAWS:
            raise CheatsheetError(f"the law table has a row this generator does not know: {law!r}")
        computed = _compute(law)
        checked = []
        for v, cell, (held, example) in zip(VIEWS, cells, computed, strict=True):
            says = cell.split()[0]
            if (says == "holds") != held:
                raise CheatsheetError(f"{law} in view {v}: the law tests say {cell!r}, the semantics says "
                                      + ("it holds" if held else f"it fails: {example}"))
            checked.append(Cell(cell, example))
        out.append(LawRow(law, tuple(checked)))
    return out, notes


def _precedence() -> list[str]:
    top = max(r.precedence for r in OPERATORS.values())
    rows = ["| level | operator | name | a chain groups |", "|---|---|---|---|"]
    for r in OPERATORS.values():
        s = r.symbol
        grouped = f"(a {s} b) {s} c" if r.assoc is Assoc.LEFT else f"a {s} (b {s} c)"
        note = " (loosest)" if r.precedence == 0 else " (tightest)" if r.precedence == top else ""
        rows.append(f"| {r.precedence} | `{s}` | {r.name}{note} | `a {s} b {s} c` is `{grouped}` |")
    return rows


_MEANING = (
    ("P , Q", "start both; end when both have ended: ✓ if both ✓, else ✗"),
    ("P ; Q", "P, then Q however P ended; ends as Q ends"),
    ("P # Q", "start both; the first to end wins, the other is stopped; left wins a tie"),
    ("P : Q", "P, then Q only if P ended ✓; if P failed the whole fails"),
    ("P :; Q", "P : (Q ; (P :; Q)) — loop; never ends ✓, fails when P fails"),
)


def generate() -> str:
    """The cheat-sheet's text."""
    rows, notes = law_rows()
    out = [
        "# DCA cheat-sheet",
        "",
        "<!-- Generated by `python -m tests.course.cheatsheet` from semantics/operators.py,",
        "     semantics/inline.py and the law tests (tests/laws/); do not edit by hand. -->",
        "",
        "## Operators, loosest first",
        "",
        *_precedence(),
        "",
        "Higher levels bind tighter: `a , b ; c # d : e` is `a , (b ; (c # (d : e)))` "
        "(`dca show TERM` brackets any term).",
        "",
        "| term | does |",
        "|---|---|",
        *(f"| `{t}` | {what} |" for t, what in _MEANING),
        "",
        "## Names in inline terms",
        "",
        "| suffix | the controller |",
        "|---|---|",
        *(f"| `a{s}` | {what} |" for s, what in SUFFIXES),
        "",
        "Labels: `start(a)`, `stop(a)` (the supervisor); `done(a)`, `fail(a)` (the world); "
        "`start(main)` … `done(main)`/`fail(main)` (the whole run).",
        "",
        "## Laws (modulo branching bisimulation)",
        "",
        "| law | exact | `--view unordered` | `--view events` |",
        "|---|---|---|---|",
    ]
    for row in rows:
        out.append(f"| `{row.law}` | " + " | ".join(c.verdict for c in row.cells) + " |")
    out += ["", "Where a law fails, the first counterexample among single-name operands:", ""]
    for row in rows:
        for v, c in zip(VIEWS, row.cells, strict=True):
            if c.counterexample is not None:
                out.append(f"* `{row.law}`, {v}: {c.counterexample}")
    out += [
        "",
        "*exact*: every label; *unordered*: each reaction one step, the set of what the "
        "supervisors did; *events*: only the world's events and the end of the run. "
        "Check one yourself: `dca equiv \"a # b\" \"b # a\" --view unordered`.",
        "",
        "Notes from the law tests:",
        "",
        *(f"> {line}" if line else ">" for line in notes.replace("``", "`").splitlines()),
        "",
    ]
    return "\n".join(out)


def main(argv: list[str]) -> int:
    text = generate()
    if "--check" in argv:
        same = TARGET.is_file() and TARGET.read_text(encoding="utf-8") == text
        if not same:
            print(f"{TARGET} is out of date: run python -m tests.course.cheatsheet", file=sys.stderr)
        return 0 if same else 1
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
