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

Exit status: 0 equivalent, 1 not equivalent (a distinguishing trace is printed), 2 bad
input (located errors, no traceback).

``dca minimise X [-o OUT.aut]`` (:func:`minimise_main`) takes the same operands and the
same options and writes the quotient modulo the equivalence as an ``.aut`` file.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TextIO

from dcaverify.bisim.generic import GenericLts, from_lts
from dcaverify.formats import AutError, read_aut, write_aut
from dcaverify.minimise import Equivalence, EquivResult, equivalent, minimise
from semantics.diagnostics import Diagnostic, render
from semantics.explore import explore
from semantics.frontend import FrontendResult, load_file, load_text
from semantics.parse import parse_term
from semantics.syntax import BinOp, Ref, Term

__all__ = ["Behaviours", "InputError", "equiv_main", "load_operand", "minimise_main", "term_spec"]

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


def _name_list(value: str) -> frozenset[str]:
    return frozenset(n.strip() for n in value.split(",") if n.strip())


def _parser(minimising: bool = False) -> argparse.ArgumentParser:
    what = 'an .aut file, a .dca spec, or a term such as "a ; b"'
    if minimising:
        p = argparse.ArgumentParser(
            prog="dca minimise",
            description="Minimise a behaviour (.aut file, .dca spec, or inline term) modulo bisimulation.",
            epilog="example: dca minimise door.dca -o door.min.aut",
        )
        p.add_argument("a", metavar="X", help=what)
        p.add_argument("-o", "--output", metavar="FILE", help="write the .aut here (default: stdout)")
    else:
        p = argparse.ArgumentParser(
            prog="dca equiv",
            description="Compare two behaviours (.aut, .dca, or inline terms) modulo bisimulation.",
            epilog='example: dca equiv "a, b" "b, a" --may-fail a',
        )
        p.add_argument("a", metavar="A", help=what)
        p.add_argument("b", metavar="B", help="the same, for the other side")
    p.add_argument(
        "--equivalence",
        "-e",
        default="branching",
        help="strong, branching (default) or divbranching (divergence-preserving branching)",
    )
    for flags, what in (
        (("--terminates",), "controllers that terminate (the default)"),
        (("--may-terminate",), "controllers that may terminate"),
        (("--forever", "--runs-forever"), "controllers that run forever"),
        (("--may-fail",), "controllers that may fail (abort by themselves)"),
    ):
        p.add_argument(*flags, default="", metavar="NAMES", help=f"{what}; comma-separated names")
    p.add_argument("--max-states", type=int, default=200_000, help="state limit of each exploration")
    return p


def _behaviours(args: argparse.Namespace) -> Behaviours:
    b = Behaviours(
        may_terminate=_name_list(args.may_terminate),
        forever=_name_list(args.forever),
        may_fail=_name_list(args.may_fail),
        terminates=_name_list(args.terminates),
    )
    clash = (b.terminates & b.forever) | (b.terminates & b.may_terminate) | (b.forever & b.may_terminate)
    if clash:
        raise InputError(
            f"error: {', '.join(sorted(clash))} given two termination clauses; "
            "give each name at most one of --terminates, --may-terminate, --forever"
        )
    return b


def _check_names(behaviours: Behaviours, operands: Sequence[str]) -> None:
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


def report(result: EquivResult, a: str, b: str, out: TextIO) -> None:
    """Print the verdict (and counterexample) for ``dca equiv``."""
    desc = result.equivalence.description
    if result.equivalent:
        print(f"equivalent ({desc})", file=out)
        return
    print(f"not equivalent ({desc})", file=out)
    print(f"  A: {a}", file=out)
    print(f"  B: {b}", file=out)
    trace = result.trace or []
    print("distinguishing trace:" if trace else "distinguishing trace: (empty)", file=out)
    for i, label in enumerate(trace, 1):
        print(f"  {i:3d}. {label}", file=out)
    if result.explanation:
        print(result.explanation, file=out)


def equiv_main(argv: list[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """The ``dca equiv`` command. Returns the exit status (0, 1 or 2)."""
    out = out or sys.stdout
    err = err or sys.stderr
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse has printed its message (or --help)
        return int(e.code) if isinstance(e.code, int) else 2
    try:
        equivalence = Equivalence.parse(args.equivalence)
    except ValueError as e:
        print(f"error: {e}", file=err)
        return 2
    if args.max_states < 1:
        print("error: --max-states must be at least 1", file=err)
        return 2
    try:
        behaviours = _behaviours(args)
        _check_names(behaviours, [args.a, args.b])
        lts_a = load_operand(args.a, "A", behaviours, args.max_states)
        lts_b = load_operand(args.b, "B", behaviours, args.max_states)
    except InputError as e:
        print(str(e), file=err)
        return 2
    result = equivalent(lts_a, lts_b, equivalence, names=("A", "B"))
    report(result, args.a, args.b, out)
    return 0 if result.equivalent else 1


def minimise_main(argv: list[str] | None = None, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """The ``dca minimise`` command: 0 written, 2 bad input."""
    out = out or sys.stdout
    err = err or sys.stderr
    try:
        args = _parser(minimising=True).parse_args(argv)
    except SystemExit as e:
        return int(e.code) if isinstance(e.code, int) else 2
    try:
        equivalence = Equivalence.parse(args.equivalence)
        if args.max_states < 1:
            raise InputError("error: --max-states must be at least 1")
        behaviours = _behaviours(args)
        _check_names(behaviours, [args.a])
        lts = load_operand(args.a, "X", behaviours, args.max_states)
    except ValueError as e:
        print(f"error: {e}", file=err)
        return 2
    except InputError as e:
        print(str(e), file=err)
        return 2
    text = write_aut(minimise(lts, equivalence))
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text)
        except OSError as e:
            print(f"{args.output}: error: cannot write: {e}", file=err)
            return 2
    else:
        out.write(text)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(equiv_main())
