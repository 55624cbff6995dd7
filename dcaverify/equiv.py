"""``dca equiv A B``: are two behaviours equivalent? If not, why not.

Each operand is one of:

* an Aldebaran file (``*.aut``), compared as it is;
* a spec file (``*.dca``), explored from its root;
* a term written inline (``"a, b"``): every name in it becomes a controller instance of
  a generated spec whose root is ``main``, with the behaviour given by ``--terminates``
  (the default), ``--may-terminate``, ``--forever`` and ``--may-fail``.

Labels of instances are compared by their path below the root (``main.a`` is written
``a``), so two terms over the same names compare naturally; the root itself is called
``main`` in every operand (``start(main)``, ``done(main)``), whatever its name in a
``.dca`` spec (its first root is used). The default equivalence
is branching bisimulation (τ-steps aside, branching kept); ``--equivalence strong`` or
``divbranching`` (which also keeps divergence, i.e. non-termination) choose another.

The commands ``dca equiv`` and ``dca minimise`` (:mod:`dcacli.equiv`) load their
operands with :func:`load_operand`; bad input is an :class:`InputError` whose message is
ready to print (located, with a hint).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from dataclasses import dataclass

from dcaverify.bisim.generic import GenericLts, from_lts
from dcaverify.formats import AutError, read_aut
from semantics.diagnostics import Diagnostic, render
from semantics.explore import explore
from semantics.frontend import FrontendResult, load_file, load_text
from semantics.parse import parse_term
from semantics.syntax import BinOp, Ref, Term

__all__ = ["Behaviours", "InputError", "check_names_used", "load_operand", "term_spec"]

ROOT = "main"


class InputError(Exception):
    """Bad input: the message is ready to print (located, with a hint)."""


@dataclass(frozen=True)
class Behaviours:
    """Controller behaviours for inline terms (names not listed: ``terminates``)."""

    may_terminate: frozenset[str] = frozenset()
    forever: frozenset[str] = frozenset()
    may_fail: frozenset[str] = frozenset()
    terminates: frozenset[str] = frozenset()

    def declaration(self, name: str) -> str:
        if name in self.forever:
            clauses = ["runs forever;"]
        elif name in self.may_terminate:
            clauses = ["may terminate;"]
        else:
            clauses = ["terminates;"]
        if name in self.may_fail:
            clauses.append("may fail;")
        return f"controller {_type_name(name)}(h) {{ {' '.join(clauses)} }}"


def _type_name(name: str) -> str:
    return f"Ctl_{name}"


def _names(term: Term) -> list[str]:
    out: list[str] = []
    stack: list[Term] = [term]
    while stack:
        t = stack.pop()
        if isinstance(t, Ref):
            if t.name.name not in out:
                out.append(t.name.name)
        else:
            assert isinstance(t, BinOp)
            stack.append(t.right)
            stack.append(t.left)
    return out


def term_spec(text: str, names: Sequence[str], behaviours: Behaviours) -> tuple[str, int]:
    """The spec of an inline term: one controller per name, root ``main``, the term on a
    line of its own. Returns the spec text and the (1-based) line the term is on."""
    decls = [behaviours.declaration(n) for n in names]
    insts = " ".join(f'{n} instof {_type_name(n)}("local");' for n in names)
    head = [
        *decls,
        f"process {ROOT}() {{",
        f"    instantiated_processes {{ {insts} }}",
        "    internal_event_actions {",
    ]
    lines = [*head, text, "    }", "}"]
    return "\n".join(lines) + "\n", len(head) + 1


def _render_all(diags: Sequence[Diagnostic], result: FrontendResult | None, text: str | None = None) -> str:
    def source(file: str) -> str | None:
        if result is not None and result.source(file) is not None:
            return result.source(file)
        return text

    return "\n".join(render(d, source) for d in diags if d.is_error)


def _strip_root(label: str, root: str = ROOT) -> str:
    """``kind(root.x.y)`` -> ``kind(x.y)``; ``kind(root)`` -> ``kind(main)`` (every operand's
    root is called ``main``, so that roots of different names compare)."""
    kind, paren, rest = label.partition("(")
    if not paren:
        return label
    path = rest[:-1]
    if path == root:
        return f"{kind}({ROOT})"
    if path.startswith(root + "."):
        return f"{kind}({path[len(root) + 1 :]})"
    return label


def load_operand(operand: str, tag: str, behaviours: Behaviours, max_states: int) -> GenericLts:
    """The LTS an operand stands for (see the module docstring); :class:`InputError` on bad input."""
    is_file = os.path.exists(operand) or operand.endswith((".aut", ".dca"))
    if is_file and not operand.endswith(".dca"):
        try:
            with open(operand, encoding="utf-8") as f:
                text = f.read()
        except (OSError, UnicodeDecodeError) as e:
            raise InputError(f"{operand}: error: cannot read the .aut file of {tag}: {e}") from None
        try:
            return read_aut(text, operand)
        except AutError as e:
            raise InputError(render(e.diagnostic(), lambda _f: text)) from None
    if is_file:
        result = load_file(operand)
        if result.model is None:
            raise InputError(_render_all(result.diagnostics, result))
        root = result.model.roots[0]
        return _explored(result, operand, max_states).relabel(lambda label: _strip_root(label, root))
    return _inline(operand, tag, behaviours, max_states)


def _inline(text: str, tag: str, behaviours: Behaviours, max_states: int) -> GenericLts:
    file = f"<{tag}>"
    term, diags = parse_term(text, file)
    if term is None:
        raise InputError(_render_all(diags, None, text) or f"{file}: error: not a term")
    names = _names(term)
    spec, line = term_spec(text, names, behaviours)
    result = load_text(spec, f"<spec of {tag}>")
    if result.model is None:
        # Errors on the term's line are the user's: show them on the term as written.
        moved: list[Diagnostic] = []
        for d in result.errors:
            if d.span.line == line and d.span.end_line == line:
                span = dataclasses.replace(d.span, file=file, line=1, end_line=1)
                moved.append(dataclasses.replace(d, span=span))
            else:
                moved.append(d)
        raise InputError("\n".join(render(d, lambda f: text if f == file else spec) for d in moved))
    return _explored(result, file, max_states).relabel(_strip_root)


def _explored(result: FrontendResult, where: str, max_states: int) -> GenericLts:
    assert result.model is not None
    lts = explore(result.model, max_states=max_states)
    if not lts.complete:
        raise InputError(
            f"{where}: error: the LTS has more than {max_states} states; "
            "raise --max-states or compare smaller terms"
        )
    return from_lts(lts)


def check_names_used(behaviours: Behaviours, operands: Sequence[str]) -> None:
    """Every name in a behaviour option must occur in an inline term."""
    used: set[str] = set()
    for op in operands:
        if os.path.exists(op) or op.endswith((".aut", ".dca")):
            continue
        term, _ = parse_term(op)
        if term is not None:
            used.update(_names(term))
    if not used:
        return
    given = behaviours.terminates | behaviours.may_terminate | behaviours.forever | behaviours.may_fail
    unknown = sorted(given - used)
    if unknown:
        raise InputError(
            f"error: {', '.join(unknown)} named in a behaviour option but in neither term; "
            f"the terms use: {', '.join(sorted(used))}"
        )
