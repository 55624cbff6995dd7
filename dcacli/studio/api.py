"""What the playground's page asks for, answered as JSON-ready dictionaries.

A :class:`Studio` holds the animation sessions of one page (a local, single-user server):

* :meth:`Studio.load` — the editor's text (a spec, or an inline term with the suffixes of
  :mod:`semantics.inline`): every diagnostic with its place (line, column, end), the term
  tree, and when the text has no errors a new animation **session** with its snapshot;
* :meth:`Studio.step` / :meth:`Studio.undo` — do event ``n`` of a session, or take the last
  one back; each answer is a :func:`snapshot`;
* :meth:`Studio.equiv` — ``dca equiv A B`` with the page's options, its text and exit code.

A snapshot is the animator's view (:class:`dcaverify.animate.Session`): the LTS state, the
events possible now (numbered as the LTS's controller events), the blocked controllers
and why, the last reaction step by step with its rules, the term tree with statuses, the
run so far, and the LTS drawn by :mod:`dcaverify.draw` with the current state highlighted
and the run marked (``svg``; ``None`` with ``svg_error`` when Graphviz is missing or the
LTS is too large to draw). Bad input is an answer with diagnostics or an ``error``, never
an exception out of the server.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import re
import threading
from dataclasses import dataclass
from typing import Any

from dcacli.operand import BehaviourError, load_operand
from dcaverify.abstraction import View, Viewed, view
from dcaverify.animate import Node, Reaction, Session, SessionError
from dcaverify.draw import Drawing, Options, PictureError, render, to_dot, trace_path
from semantics.diagnostics import Diagnostic
from semantics.explore import explore
from semantics.frontend import FrontendResult, load_text

__all__ = ["MAX_DRAWN", "MAX_STATES", "Studio", "StudioError", "is_spec_text", "snapshot"]

#: States explored per session, and the most that are drawn (a bigger LTS is not drawn).
MAX_STATES = 20_000
MAX_DRAWN = 400

_SPEC_WORD = re.compile(r"^\s*(process|controller|import)\b", re.MULTILINE)


class StudioError(Exception):
    """A request the studio cannot answer (an unknown session, a malformed request)."""


def is_spec_text(text: str) -> bool:
    """Whether the editor holds a spec (a ``process``, ``controller`` or ``import`` at the
    start of a line) rather than an inline term."""
    return _SPEC_WORD.search(text) is not None


def _diagnostic(d: Diagnostic) -> dict[str, Any]:
    return d.to_json()


def _node(n: Node) -> dict[str, Any]:
    # Iterative: a long chain of terms makes a deep tree.
    root: dict[str, object] = {}
    stack: list[tuple[Node, dict[str, object]]] = [(n, root)]
    while stack:
        cur, out = stack.pop()
        kids: list[dict[str, object]] = [{} for _ in cur.children]
        out.update(text=cur.text, status=cur.status, where=cur.where, group=cur.is_group,
                   over=cur.over, children=kids)
        stack += list(zip(cur.children, kids, strict=True))
    return root


def _reaction(r: Reaction) -> dict[str, Any]:
    return {
        "event": r.event,
        "diverged": r.diverged,
        "steps": [{"label": s.label, "rule": s.rule, "where": s.where} for s in r.steps],
    }


def _relative(label: str, root: str) -> str:
    kind, paren, rest = label.partition("(")
    path = rest[:-1]
    if paren and path.startswith(root + "."):
        return f"{kind}({path[len(root) + 1 :]})"
    if paren and path == root:
        return f"{kind}(main)"
    return label


@dataclass
class _Live:
    session: Session
    viewed: Viewed
    title: str


def _svg(live: _Live) -> tuple[str | None, str | None]:
    s, v = live.session, live.viewed
    if v.lts.n_states > MAX_DRAWN:
        return None, f"the LTS has {v.lts.n_states} states: too many to draw (at most {MAX_DRAWN})"
    path, end = trace_path(v.lts, s.trace, weak=False)
    here = s.state if s.state is not None else end
    opts = Options(highlight=here, marked=frozenset(path), title=live.title)
    try:
        return render(to_dot(Drawing.of(v), opts), "svg").decode("utf-8"), None
    except PictureError as e:
        return None, str(e)


def snapshot(sid: str, live: _Live) -> dict[str, Any]:
    """Where session ``sid`` is, for the page (see the module docstring)."""
    s = live.session
    svg, svg_error = _svg(live)
    lts = s.lts
    return {
        "session": sid,
        "state": s.state,
        "depth": s.depth,
        "ended": s.ended,
        "diverged": s.diverged,
        "root_status": s.root_status,
        "events": [{"number": e.number, "label": e.label} for e in s.events],
        "blocked": [{"instance": b.instance, "reason": b.reason} for b in s.blocked],
        "reaction": _reaction(s.last),
        "trace": s.trace,
        "tree": _node(s.tree()),
        "lts": {"states": lts.n_states, "transitions": len(lts.transitions), "complete": lts.complete}
        if lts is not None else None,
        "svg": svg,
        "svg_error": svg_error,
    }


class Studio:
    """The sessions of one page; each method answers one request (see the module docstring)."""

    def __init__(self, max_states: int = MAX_STATES) -> None:
        self.max_states = max_states
        self._sessions: dict[str, _Live] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()

    def _front(self, text: str, file: str) -> FrontendResult:
        if is_spec_text(text):
            return load_text(text, file)
        return load_operand(text.strip(), None, file)

    def load(self, text: str, file: str = "<editor>") -> dict[str, Any]:
        """Diagnostics for the editor's text and, without errors, a new session."""
        if not text.strip():
            return {"kind": "empty", "diagnostics": [], "ok": False, "snapshot": None}
        kind = "spec" if is_spec_text(text) else "term"
        try:
            result = self._front(text, file)
        except BehaviourError as e:
            return {"kind": kind, "diagnostics": [], "ok": False, "error": str(e), "snapshot": None}
        out: dict[str, Any] = {
            "kind": kind,
            "diagnostics": [_diagnostic(d) for d in result.diagnostics],
            "ok": result.model is not None,
            "snapshot": None,
        }
        model = result.model
        if model is None:
            return out
        if not model.roots:
            out["error"] = "the spec has no root process to animate"
            return out
        root = model.roots[0]
        lts = explore(model, root, max_states=self.max_states)
        try:
            session = Session(model, root, lts)
        except SessionError as e:
            out["error"] = str(e)
            return out
        viewed = view(lts, View.EXACT, lambda label: _relative(label, root))
        title = text.strip() if kind == "term" else f"{file}: {root}"
        live = _Live(session, viewed, title)
        with self._lock:
            sid = str(next(self._ids))
            self._sessions = {sid: live, **dict(list(self._sessions.items())[:15])}  # keep a few
        out["snapshot"] = snapshot(sid, live)
        out["roots"] = list(model.roots)
        return out

    def _live(self, sid: str) -> _Live:
        live = self._sessions.get(sid)
        if live is None:
            raise StudioError(f"no session {sid!r} (the text was edited since: it has a new one)")
        return live

    def step(self, sid: str, number: int) -> dict[str, Any]:
        live = self._live(sid)
        try:
            live.session.step(number)
        except SessionError as e:
            return {"error": str(e), "snapshot": snapshot(sid, live)}
        return {"snapshot": snapshot(sid, live)}

    def undo(self, sid: str) -> dict[str, Any]:
        live = self._live(sid)
        try:
            live.session.undo()
        except SessionError as e:
            return {"error": str(e), "snapshot": snapshot(sid, live)}
        return {"snapshot": snapshot(sid, live)}

    def equiv(self, a: str, b: str, options: list[str]) -> dict[str, Any]:
        """``dca equiv A B OPTIONS``: its exit code and what it printed."""
        from dcacli.main import dca_main  # the command registry imports this package

        buf = io.StringIO()
        # One request at a time redirects the process's output (the server is single-threaded).
        with self._lock, contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
            try:
                code = dca_main(["equiv", a, b, *options])
            except SystemExit as e:  # a usage error: argparse has printed why
                code = e.code if isinstance(e.code, int) else 2
        return {"exit_code": code, "equivalent": code == 0, "output": buf.getvalue()}
