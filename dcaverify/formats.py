"""LTS exports and imports: Aldebaran ``.aut``, Graphviz ``.dot``, and JSON.

* :func:`write_aut` / :func:`read_aut` — the Aldebaran format of CADP and mCRL2::

      des (0, 3, 4)
      (0,"start(main)",1)
      (1,"done(main.a)",2)
      ...

  The header is ``des (initial, number of transitions, number of states)``; labels are
  the §3 label strings verbatim, ``tau`` for the internal action.
  :func:`read_aut` reads any ``.aut`` file into a :class:`~dcaverify.bisim.generic.GenericLts`
  and reports malformed input as an :class:`AutError` naming the line and column.
* :func:`write_dot` — Graphviz: stable configurations are circles, states inside a
  reaction chain small grey dots, final states double circles; the initial state has an
  arrow from nowhere; controller events are drawn bold, reaction steps thin.
* :func:`write_json_lts` — every state with its :class:`~semantics.lts.StateInfo`, every
  transition with its label and term position (and, given the model, its source place).
"""

from __future__ import annotations

import json
import re

from dcaverify.bisim.generic import TAU, GenericLts, from_lts
from semantics.diagnostics import Diagnostic, error
from semantics.lts import Lts
from semantics.model import Model
from semantics.span import Span

__all__ = ["AutError", "read_aut", "write_aut", "write_dot", "write_json_lts"]


# ------------------------------------------------------------------ Aldebaran
def write_aut(lts: Lts | GenericLts) -> str:
    """The Aldebaran text of ``lts`` (transitions in their order, one per line)."""
    g = from_lts(lts) if isinstance(lts, Lts) else lts
    lines = [f"des ({g.initial}, {len(g.transitions)}, {g.n_states})"]
    for s, a, t in g.transitions:
        if '"' in a:  # cannot happen for §3 labels; keep the file readable by other tools
            raise ValueError(f"label {a!r} contains a double quote, which .aut cannot hold")
        lines.append(f'({s},"{a}",{t})')
    return "\n".join(lines) + "\n"


class AutError(ValueError):
    """A malformed ``.aut`` file: ``file:line:column: message``."""

    def __init__(self, file: str, line: int, column: int, message: str, hint: str | None = None) -> None:
        super().__init__(f"{file}:{line}:{column}: {message}")
        self.file = file
        self.line = line
        self.column = column
        self.message = message
        self.hint = hint

    def diagnostic(self) -> Diagnostic:
        """As a diagnostic (code ``E0005``), for rendering like the checker's errors."""
        span = Span(self.file, self.line, self.column, self.line, self.column + 1)
        return error("E0005", self.message, span, self.hint)


_HEADER = re.compile(r"des\s*\(\s*(\d+)\s*,\s*(\d+)\s*,\s*(\d+)\s*\)\s*$")
_QUOTED = re.compile(r'\(\s*(\d+)\s*,\s*"([^"]*)"\s*,\s*(\d+)\s*\)\s*$')
_BARE = re.compile(r"\(\s*(\d+)\s*,\s*([^,\"]*?)\s*,\s*(\d+)\s*\)\s*$")


def read_aut(text: str, file: str = "<aut>") -> GenericLts:
    """Parse an Aldebaran file. Labels may be quoted (``"a(b)"``) or bare (``tau``); ``i``
    is read as ``tau`` (CADP's name for the internal action). Raises :class:`AutError`
    for anything malformed: a bad header, a bad transition line, a state out of range, or
    a transition count that does not match the header."""
    lines = text.splitlines()
    numbered = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip()]
    if not numbered:
        raise AutError(file, 1, 1, "empty file: expected the header `des (initial, transitions, states)`")
    hline, header = numbered[0]
    m = _HEADER.match(header.strip())
    if m is None:
        raise AutError(
            file,
            hline,
            _col(header),
            f"bad header {header.strip()[:60]!r}",
            "the first line is `des (initial, number of transitions, number of states)`",
        )
    initial, n_trans, n_states = (int(g) for g in m.groups())
    if n_states < 1:
        raise AutError(file, hline, _col(header), "the header declares no states; an LTS has at least one")
    if initial >= n_states:
        raise AutError(
            file, hline, _col(header), f"initial state {initial} is not a state (0..{n_states - 1})"
        )
    trans: list[tuple[int, str, int]] = []
    for lineno, ln in numbered[1:]:
        body = ln.strip()
        mt = _QUOTED.match(body) or _BARE.match(body)
        if mt is None:
            raise AutError(
                file, lineno, _col(ln), f"bad transition {body[:60]!r}", 'write it as `(src, "label", dst)`'
            )
        src, label, dst = int(mt.group(1)), mt.group(2), int(mt.group(3))
        for state in (src, dst):
            if state >= n_states:
                raise AutError(
                    file,
                    lineno,
                    _col(ln),
                    f"state {state} is out of range: the header declares states 0..{n_states - 1}",
                )
        if label in ("i", ""):
            label = TAU
        trans.append((src, label, dst))
    if len(trans) != n_trans:
        last = numbered[-1][0]
        raise AutError(
            file,
            hline,
            _col(header),
            f"the header declares {n_trans} transitions but the file has {len(trans)} (last line {last})",
            "fix the second number of the header",
        )
    return GenericLts(initial, n_states, tuple(trans))


def _col(line: str) -> int:
    return len(line) - len(line.lstrip()) + 1


# ------------------------------------------------------------------ Graphviz
def _dot_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def write_dot(lts: Lts | GenericLts, model: Model | None = None) -> str:
    """Graphviz text of ``lts``. With a :class:`~semantics.lts.Lts`: stable states are
    circles (tooltip: the running instances), chain states small grey points, final states
    (the root ended, or no successor) double circles; controller events bold. With a
    ``model``, each transition's tooltip names the term and source line that caused it."""
    out = [
        "digraph lts {",
        "  rankdir=LR;",
        '  node [fontname="Helvetica", fontsize=10];',
        '  edge [fontname="Helvetica", fontsize=9];',
        '  __start [shape=point, width=0.05, label=""];',
    ]
    if isinstance(lts, Lts):
        has_out = {t.src for t in lts.transitions}
        for s, info in enumerate(lts.states):
            final = info.root.ended or s not in has_out
            tip = "running: " + (", ".join(sorted(info.running)) or "nothing")
            if final:
                attrs = f'shape=doublecircle, label="{s}"'
            elif info.stable:
                attrs = f'shape=circle, label="{s}"'
            else:
                attrs = 'shape=point, width=0.08, color=gray50, label=""'
            out.append(f"  {s} [{attrs}, tooltip={_dot_string(tip)}];")
        out.append(f"  __start -> {lts.initial};")
        for t in lts.transitions:
            edge = [f"label={_dot_string(str(t.label))}"]
            edge.append("style=bold" if t.world else "color=gray30")
            if model is not None and t.pos is not None and 0 <= t.pos < len(model.positions):
                p = model.positions[t.pos]
                edge.append(f"tooltip={_dot_string(f'{p.span}: {p.text}')}")
            out.append(f"  {t.src} -> {t.dst} [{', '.join(edge)}];")
    else:
        g = lts
        has_out = {src for src, _a, _t in g.transitions}
        for s in range(g.n_states):
            shape = "circle" if s in has_out else "doublecircle"
            out.append(f'  {s} [shape={shape}, label="{s}"];')
        out.append(f"  __start -> {g.initial};")
        for src, a, dst in g.transitions:
            style = ", style=dashed" if a == TAU else ""
            out.append(f"  {src} -> {dst} [label={_dot_string(a)}{style}];")
    out.append("}")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ JSON
def write_json_lts(lts: Lts, model: Model | None = None) -> str:
    """JSON text: ``{"version": 1, "root", "initial", "complete", "states": [...],
    "transitions": [...]}``. A state: ``id``, ``stable``, ``root`` (idle/running/done/failed),
    sorted ``running``, ``enabled``, ``blocked``, ``fed``. A transition: ``src``, ``label``,
    ``dst``, ``world`` (a controller event), ``pos`` (term position or null) and, with a
    ``model``, ``source``: ``{"file", "line", "column", "text"}`` of that position."""
    states = [
        {
            "id": i,
            "stable": info.stable,
            "root": info.root.value,
            "running": sorted(info.running),
            "enabled": sorted(info.enabled),
            "blocked": sorted(info.blocked),
            "fed": sorted(info.fed),
        }
        for i, info in enumerate(lts.states)
    ]
    transitions: list[dict[str, object]] = []
    for t in lts.transitions:
        entry: dict[str, object] = {
            "src": t.src,
            "label": str(t.label),
            "dst": t.dst,
            "world": t.world,
            "pos": t.pos,
        }
        if model is not None and t.pos is not None and 0 <= t.pos < len(model.positions):
            p = model.positions[t.pos]
            entry["source"] = {
                "file": p.span.file,
                "line": p.span.line,
                "column": p.span.column,
                "text": p.text,
            }
        transitions.append(entry)
    doc = {
        "version": 1,
        "root": lts.root,
        "initial": lts.initial,
        "complete": lts.complete,
        "states": states,
        "transitions": transitions,
    }
    return json.dumps(doc, indent=1) + "\n"
