"""``dca prove FORMULA SPEC|TERM|FILE.aut``: a property checked on anything, with its witness.

FORMULA is one of the property patterns of ``docs/language.md`` §5 (``never S``,
``always S``, ``after E1 eventually E2``, ``E2 only after E1``, ``formula "…"``) or a bare
μ-calculus formula (``'[true*] <true* . done(main)> true'``). On a spec or an inline term
it is checked as a property of the root (paths relative to the root, ``main`` for the
root itself in a term) by the same code as a spec's own ``properties`` section
(:func:`dcaverify.checks.properties.check_properties`), so response is under weak
fairness and every witness is the shortest. On an ``.aut`` file, whose states say
nothing of what runs, only formulas over labels work (labels as the file writes them);
``never``/``always``/``running``/``stable`` are refused there, and ``final`` is a state
without successors.

Exit codes: 0 the formula holds, 1 it does not (with the witness or counterexample the
checker gives), 2 bad input, 6 inconclusive (the state limit stopped the exploration).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.operand import add_behaviour_arguments, model_of, suffix_help
from dcacli.options import add_max_states
from dcacli.registry import Subcommand
from dcaverify.checks.properties import check_properties
from dcaverify.formats import AutError, read_aut
from dcaverify.logic.checker import ModelChecker, counterexample_run
from dcaverify.verdict import Status
from semantics import syntax as ast
from semantics.diagnostics import Diagnostic, error, render
from semantics.elab_formulas import parse_property_formula, resolve_formulas
from semantics.explore import explore
from semantics.formula import syntax as fs
from semantics.formula.parse import FormulaError, Origin, parse_formula
from semantics.lts import Label, Lts, RootStatus, StateInfo, Transition
from semantics.model import Model, PropertyDecl
from semantics.parse import parse
from semantics.span import Span

__all__ = ["COMMAND", "parse_claim"]

_FILE = "<formula>"
_PREFIX = "process P() { properties {\n"


def _moved(d: Diagnostic) -> Diagnostic:
    s = d.span
    if s.file != "<wrapped>":
        return d
    span = Span(_FILE, max(1, s.line - 1), s.column, max(1, s.end_line - 1), s.end_column)
    return dataclasses.replace(d, span=span, message=d.message.replace(" in `properties` of process `P`", ""))


def parse_claim(text: str) -> tuple[ast.NamedProperty | None, list[Diagnostic]]:
    """FORMULA as a property: a pattern, or a bare formula read as ``formula "…"``."""
    spec, diags = parse(f"{_PREFIX}{text};\n}} }}\n", "<wrapped>")
    if spec is not None:
        decl = spec.items[0]
        assert isinstance(decl, ast.ProcessDecl)
        section = decl.sections[0]
        assert isinstance(section, ast.PropertiesSection)
        if len(section.properties) == 1:
            return section.properties[0], []
    where = Span(_FILE, 1, 1, 1, len(text) + 1)
    try:
        parse_formula(text, Origin(_FILE, 1, 1))
    except FormulaError as e:
        words = text.split()
        if words and (words[0] in ("never", "always", "after", "formula") or "only" in words):
            return None, [_moved(d) for d in diags]
        return None, [error("E0212", e.message, e.span, e.hint)]
    lit = ast.StringLit(text, Span(_FILE, 1, 0, 1, len(text) + 1))
    return ast.NamedProperty(None, ast.Formula(lit, where), where), []


def _paths(node: object) -> list[ast.PathRef]:
    out: list[ast.PathRef] = []
    todo = [node]
    while todo:
        x = todo.pop()
        if isinstance(x, ast.PathRef):
            out.append(x)
        elif dataclasses.is_dataclass(x) and not isinstance(x, type):
            todo += [getattr(x, f.name) for f in dataclasses.fields(x)]
    return out


def _decl(model: Model, root: str, claim: ast.NamedProperty) -> PropertyDecl | list[Diagnostic]:
    """The claim as a property of ``root``: formulas parsed and resolved, paths checked."""
    decl = PropertyDecl(root, claim)
    if isinstance(claim.prop, ast.Formula):
        f = parse_property_formula(claim.prop)
        if isinstance(f, Diagnostic):
            return [_moved(f)]
        done, diags = resolve_formulas([decl], {id(claim): f}, model.instances)
        return [_moved(d) for d in diags] if diags else done[0]
    bad = []
    for p in _paths(claim.prop):
        path = decl.resolve(tuple(x.name for x in p.parts))
        if path not in model.instances:
            hint = "paths are relative to the root; the instances are: " + ", ".join(
                sorted(x[len(root) + 1 :] for x in model.instances if x != root)[:12]
            )
            bad.append(
                error("E0210", f"`{'.'.join(x.name for x in p.parts)}` names no instance", p.span, hint)
            )
    return [_moved(d) for d in bad] if bad else decl


def _relative(label: str, root: str) -> str:
    kind, paren, rest = label.partition("(")
    path = rest[:-1]
    if paren and path.startswith(root + "."):
        return f"{kind}({path[len(root) + 1 :]})"
    return label


def _print_trace(trace: list[str], cycle_start: int | None) -> None:
    if not trace:
        return
    print("witness:" if cycle_start is None else "witness (a lasso: the steps from * repeat for ever):")
    for i, label in enumerate(trace):
        mark = "*" if cycle_start is not None and i == cycle_start else " "
        print(f"  {mark}{i + 1:3d}. {label}")


def _prove_model(args: argparse.Namespace, claim: ast.NamedProperty, model: Model, outcome: Outcome) -> int:
    root = model.roots[0] if model.roots else None
    if root is None:
        print("error: the spec has no root process", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    decl = _decl(model, root, claim)
    if isinstance(decl, list):
        for d in decl:
            print(render(d, lambda f: args.formula if f == _FILE else model.sources.get(f)), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    lts = explore(model, root, max_states=args.max_states)
    (result,) = check_properties(dataclasses.replace(model, properties=(decl,)), lts)
    code = {Status.PASS: ExitCode.OK, Status.FAIL: ExitCode.CHECK_FAILED, Status.WARN: ExitCode.INCONCLUSIVE}
    outcome.settle(code[result.status])
    print("holds" if result.status is Status.PASS else "does not hold" if result.failed else "inconclusive")
    print(f"  {result.message}")
    _print_trace([_relative(t, root) for t in result.trace], result.cycle_start)
    return outcome.code


def _aut_lts(path: str) -> Lts:
    with open(path, encoding="utf-8") as f:
        text = f.read()
    g = read_aut(text, path)
    out = [[] for _ in range(g.n_states)]  # type: list[list[int]]
    trans: list[Transition] = []
    for i, (s, a, t) in enumerate(g.transitions):
        trans.append(Transition(s, Label.parse(a), t))
        out[s].append(i)
    states = tuple(
        StateInfo(stable=True, root=RootStatus.RUNNING if out[s] else RootStatus.DONE)
        for s in range(g.n_states)
    )
    return Lts("main", g.initial, states, tuple(trans))


def _state_words(f: fs.Formula) -> list[str]:
    found: list[str] = []
    todo: list[object] = [f]
    while todo:
        x = todo.pop()
        if isinstance(x, fs.FRunning):
            found.append("running(…)")
        elif isinstance(x, fs.FStable):
            found.append("stable")
        elif dataclasses.is_dataclass(x) and not isinstance(x, type):
            todo += [getattr(x, fl.name) for fl in dataclasses.fields(x)]
    return found


def _prove_aut(args: argparse.Namespace, claim: ast.NamedProperty, outcome: Outcome) -> int:
    if not isinstance(claim.prop, ast.Formula):
        print(
            "error: on an .aut file only formulas over labels can be checked (its states say nothing "
            "of what runs); write the property as a formula, e.g. '[true*] <true* . done(main)> true'",
            file=sys.stderr,
        )
        return outcome.settle(ExitCode.SPEC_ERRORS)
    try:
        lts = _aut_lts(args.operand)
        f = parse_formula(claim.prop.text.value, Origin(_FILE, 1, 1))
    except OSError as e:
        print(f"{args.operand}: error: cannot read: {e.strerror or e}", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    except AutError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    except ValueError as e:
        print(f"{args.operand}: error: {e} (dca prove reads .aut files with DCA labels)", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    words = _state_words(f)
    if words:
        print(f"error: an .aut file does not say which states are {' or '.join(words)}", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    mc = ModelChecker(lts)
    if mc.holds(f):
        outcome.settle(ExitCode.OK)
        print("holds")
        return outcome.code
    outcome.settle(ExitCode.CHECK_FAILED)
    path, cycle = counterexample_run(mc, f)
    print("does not hold")
    print("  " + ("counterexample below" if path else "in the initial state (no single trace shows why)"))
    _print_trace([str(lts.transitions[t].label) for t in path], cycle)
    return outcome.code


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "formula", metavar="FORMULA", help="a property pattern (never …, always …, …) or a formula"
    )
    p.add_argument(
        "operand", metavar="SPEC|TERM|FILE.aut", help="a .dca file, an inline term, or an .aut file"
    )
    add_max_states(p, 1_000_000, "explore at most N states")
    add_behaviour_arguments(p)
    p.epilog = (
        "examples: dca prove 'never running(a) && running(b)' 'a ; b'\n"
        "          dca prove 'after start(a) eventually done(b)' 'a , b?'\n"
        "          dca prove '[true*] <true* . done(main)> true' door.min.aut\n\n"
        f"{suffix_help()}\n\n{p.epilog or ''}"
    )


def run(args: argparse.Namespace, outcome: Outcome) -> int:
    claim, diags = parse_claim(args.formula)
    if claim is None:
        for d in diags:
            print(render(d, lambda _f: args.formula), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if args.operand.endswith(".aut") or (os.path.isfile(args.operand) and not args.operand.endswith(".dca")):
        return _prove_aut(args, claim, outcome)
    model = model_of(args)
    if model is None:
        return outcome.settle(ExitCode.SPEC_ERRORS)
    return _prove_model(args, claim, model, outcome)


COMMAND = Subcommand(
    "prove",
    "check a property or mu-calculus formula on a spec, an inline term or an .aut file",
    configure,
    run,
    (
        ExitCode.OK,
        ExitCode.CHECK_FAILED,
        ExitCode.SPEC_ERRORS,
        ExitCode.INTERNAL,
        ExitCode.INCONCLUSIVE,
        ExitCode.INTERRUPTED,
    ),
)
