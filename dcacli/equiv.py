"""``dca equiv A B``, ``dca refines SPEC IMPL`` and ``dca minimise X``: behaviours compared,
refined or minimised.

The operands (``.aut`` files, ``.dca`` specs, inline terms) and the behaviour options of
inline terms are those of :mod:`dcaverify.equiv`; what is compared is the operand seen
through ``--view`` and ``--hide``/``--rename`` (:mod:`dcaverify.abstraction`).

* ``dca equiv`` prints the verdict and, when the two differ, a distinguishing trace (and
  with ``--formula`` a distinguishing Hennessy–Milner formula, also in the μ-calculus of
  ``formula "…"`` properties): exit 0 equivalent, 1 not equivalent, 2 bad input.
* ``dca refines`` checks ``SPEC ⊑ IMPL`` in FDR's traces, stable failures or
  failures-divergences model (``--model T|F|FD``, default FD) and prints the
  counterexample (a trace; a trace and a refusal; a diverging trace): exit 0 refines,
  1 does not, 2 bad input.
* ``dca minimise`` writes the quotient as an ``.aut`` file (``-o FILE``, default stdout):
  exit 0 written, 2 bad input.

Each draws its LTSs with ``--svg``/``--png`` (``equiv``/``refines``: the two side by side,
the counterexample's run in red). Bad input is a located error, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.exports import add_picture_arguments, picture_targets, projection
from dcacli.guard import Outcome
from dcacli.operand import suffix_help
from dcacli.options import add_max_states
from dcacli.registry import Subcommand
from dcaverify.abstraction import LabelMap, LabelMapError, View, Viewed, view, view_generic
from dcaverify.bisim.formula import show
from dcaverify.bisim.mucalc import to_mucalculus
from dcaverify.draw import Drawing, Options, PictureError, side_by_side, to_dot, trace_path, write_picture
from dcaverify.equiv import Behaviours, InputError, Operand, check_names_used, load
from dcaverify.formats import write_aut
from dcaverify.minimise import (
    Equivalence,
    EquivResult,
    Relation,
    equivalent,
    legend,
    parse_relation,
    quotient,
)
from dcaverify.refinement import RefinementModel, RefinementResult, Violation, refines
from semantics.formula.syntax import show as show_mu

__all__ = ["EQUIV", "MINIMISE", "REFINES", "report"]

_WHAT = 'an .aut file, a .dca spec, or a term such as "a ; b?!" (suffixes below)'


def _relation(text: str) -> Relation:
    try:
        return parse_relation(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _equivalence(text: str) -> Equivalence:
    try:
        return Equivalence.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _view(text: str) -> View:
    try:
        return View.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _model(text: str) -> RefinementModel:
    try:
        return RefinementModel.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _common(p: argparse.ArgumentParser) -> None:
    for flags, what in (
        (("--terminates",), "controllers that terminate (the default)"),
        (("--may-terminate",), "controllers that may terminate"),
        (("--forever", "--runs-forever"), "controllers that run forever"),
        (("--may-fail",), "controllers that may fail (abort by themselves)"),
    ):
        p.add_argument(*flags, default="", metavar="NAMES", help=f"{what}; comma-separated names")
    seen = p.add_argument_group("what is compared")
    seen.add_argument(
        "--view",
        type=_view,
        default=View.EXACT,
        help="exact (every label, the default); events (only controller events and the root's end "
        "are visible); unordered (each reaction chain one step, its labels as a set)",
    )
    seen.add_argument(
        "--hide",
        action="append",
        default=[],
        metavar="PATTERN",
        help="make matching labels internal (tau); * matches any text, e.g. 'start(*)'; repeatable",
    )
    seen.add_argument(
        "--rename",
        action="append",
        default=[],
        metavar="FROM=TO",
        help="rename matching labels (after hiding), e.g. 'done(a)=done(b)', 'done(*)=end(*)'; repeatable",
    )
    add_max_states(p, 200_000, "state limit of each exploration")
    add_picture_arguments(p, collapse=False)
    p.epilog = f"{suffix_help()}\n\n{p.epilog or ''}"


def configure_equiv(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="A", help=_WHAT)
    p.add_argument("b", metavar="B", help="the same, for the other side")
    p.add_argument(
        "--equivalence",
        "--eq",
        "-e",
        type=_relation,
        default="branching",
        help="strong, branching (default), divbranching (divergence-preserving branching), "
        "trace or weak-trace",
    )
    p.add_argument(
        "--formula",
        "--counter-example",
        action="store_true",
        help="for a bisimulation, also print a distinguishing Hennessy-Milner formula",
    )
    _common(p)
    p.epilog = (
        'examples: dca equiv "a, b" "b, a" --may-fail a\n'
        "          dca equiv \"a, b\" \"b, a\" --hide 'start(*)'\n\n" + (p.epilog or "")
    )


def configure_refines(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC", help=_WHAT + ": the specification")
    p.add_argument("impl", metavar="IMPL", help="the same: the implementation that should refine SPEC")
    p.add_argument(
        "--model",
        "-m",
        type=_model,
        default="FD",
        help="T (traces), F (stable failures) or FD (failures-divergences, the default)",
    )
    _common(p)
    p.epilog = f"example: dca refines \"a ; b\" \"a : b\" --model F --hide 'start(*)'\n\n{p.epilog or ''}"


def configure_minimise(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="X", help=_WHAT)
    p.add_argument("-o", "--output", metavar="FILE", help="write the .aut here (default: stdout)")
    p.add_argument(
        "--equivalence",
        "--eq",
        "-e",
        type=_equivalence,
        default="branching",
        help="strong, branching (default) or divbranching (divergence-preserving branching)",
    )
    _common(p)
    p.epilog = f"example: dca minimise door.dca -o door.min.aut\n\n{p.epilog or ''}"


def _name_list(value: str) -> frozenset[str]:
    return frozenset(n.strip() for n in value.split(",") if n.strip())


def behaviours(args: argparse.Namespace) -> Behaviours:
    """The behaviour options as :class:`Behaviours`; :class:`InputError` for a name given two
    termination clauses."""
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


def _labels(args: argparse.Namespace) -> LabelMap:
    try:
        return LabelMap.parse(args.hide, args.rename)
    except LabelMapError as e:
        raise InputError(f"error: {e}") from None


def seen(op: Operand, tag: str, which: View, labels: LabelMap) -> Viewed:
    """The operand through ``which`` and ``labels``; :class:`InputError` for a view an
    ``.aut`` file cannot have."""
    if op.lts is None:
        if which is not View.EXACT:
            raise InputError(
                f"error: {tag} is an .aut file, which does not say which steps are controller events "
                f"or reactions; --view {which.value} needs a spec or a term"
            )
        return view_generic(op.generic, labels)
    return view(op.lts, which, op.name, labels)


def _load_all(args: argparse.Namespace, operands: list[tuple[str, str]]) -> list[Viewed]:
    b = behaviours(args)
    check_names_used(b, [text for text, _tag in operands])
    labels = _labels(args)
    loaded = [(load(text, tag, b, args.max_states), tag) for text, tag in operands]
    every = frozenset(a for op, _tag in loaded for a in op.generic.labels)
    for pattern in labels.unused(every):
        print(f"warning: {pattern!r} matches no label of the operands", file=sys.stderr)
    return [seen(op, tag, args.view, labels) for op, tag in loaded]


def _draw(
    args: argparse.Namespace, pictures: list[tuple[Drawing, Options]], title: str = ""
) -> ExitCode | None:
    targets = picture_targets(args)
    if not targets:
        return None
    if len(pictures) == 1:
        text = to_dot(*pictures[0])
    else:
        (da, oa), (db, ob) = pictures
        text = side_by_side(da, oa, db, ob, title)
    try:
        for path, fmt in targets:
            write_picture(text, path, fmt)
    except PictureError as e:
        print(str(e), file=sys.stderr)
        return ExitCode.SPEC_ERRORS
    return None


def _marked(
    v: Viewed, trace: list[str], weak: bool, project: tuple[str, ...] | None, title: str
) -> Options:
    path, end = trace_path(v.lts, trace, weak)
    return Options(project=project, highlight=end, marked=frozenset(path), title=title)


def report(result: EquivResult, a: str, b: str, out: TextIO) -> None:
    """Print the verdict (and counterexample) of ``dca equiv``."""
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


def report_formula(result: EquivResult, out: TextIO) -> None:
    """``--formula``: the distinguishing formula, and as a μ-calculus formula when it has one."""
    if result.formula is None:
        return
    weak = result.equivalence.weak
    holder, other = ("A", "B") if result.formula_holder == 0 else ("B", "A")
    print(f"distinguishing formula ({holder} satisfies it, {other} does not):", file=out)
    print(f"  {show(result.formula)}", file=out)
    print(f"  ({legend(weak)})", file=out)
    mu = to_mucalculus(result.formula)
    if mu is not None:
        print("as a formula property (dca's μ-calculus, labels as above):", file=out)
        print(f"  {show_mu(mu)}", file=out)


def run_equiv(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca equiv A B``."""
    try:
        va, vb = _load_all(args, [(args.a, "A"), (args.b, "B")])
    except InputError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    relation = args.equivalence
    result = equivalent(va.lts, vb.lts, relation, names=("A", "B"), with_formula=args.formula)
    trace = result.trace or []
    proj = projection(args)
    pics = [
        (Drawing.of(va), _marked(va, trace, relation.weak, proj, f"A: {args.a}")),
        (Drawing.of(vb), _marked(vb, trace, relation.weak, proj, f"B: {args.b}")),
    ]
    verdict = "equivalent" if result.equivalent else "not equivalent"
    failed = _draw(args, pics, f"{verdict} ({relation.description})")
    if failed is not None:
        return outcome.settle(failed)
    outcome.settle(ExitCode.OK if result.equivalent else ExitCode.CHECK_FAILED)
    report(result, args.a, args.b, sys.stdout)
    if args.formula:
        report_formula(result, sys.stdout)
    return outcome.code


def report_refinement(result: RefinementResult, spec: str, impl: str, out: TextIO) -> None:
    """Print the verdict (and counterexample) of ``dca refines``."""
    c = result.counterexample
    head, _, why = result.explain("SPEC", "IMPL").partition("\n")
    print(head, file=out)
    if c is None:
        return
    print(f"  SPEC: {spec}", file=out)
    print(f"  IMPL: {impl}", file=out)
    kind = {
        Violation.TRACE: "trace",
        Violation.REFUSAL: "trace, then a refusal",
        Violation.DIVERGENCE: "trace, then divergence",
    }[c.violation]
    print(f"counterexample ({kind}):" if c.trace else f"counterexample ({kind}): (empty trace)", file=out)
    for i, label in enumerate(c.trace, 1):
        print(f"  {i:3d}. {label}", file=out)
    if c.violation is Violation.REFUSAL:
        print(f"  refuses {{{', '.join(sorted(c.refusal))}}}", file=out)
    elif c.violation is Violation.DIVERGENCE:
        print("  diverges (internal steps for ever)", file=out)
    print(why, file=out)


def run_refines(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca refines SPEC IMPL``."""
    try:
        vs, vi = _load_all(args, [(args.spec, "SPEC"), (args.impl, "IMPL")])
    except InputError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    result = refines(vs.lts, vi.lts, args.model)
    trace = list(result.counterexample.trace) if result.counterexample else []
    proj = projection(args)
    pics = [
        (Drawing.of(vs), _marked(vs, trace, True, proj, f"SPEC: {args.spec}")),
        (Drawing.of(vi), _marked(vi, trace, True, proj, f"IMPL: {args.impl}")),
    ]
    failed = _draw(args, pics, result.explain("SPEC", "IMPL").partition("\n")[0])
    if failed is not None:
        return outcome.settle(failed)
    outcome.settle(ExitCode.OK if result.holds else ExitCode.CHECK_FAILED)
    report_refinement(result, args.spec, args.impl, sys.stdout)
    return outcome.code


def run_minimise(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca minimise X [-o FILE]``."""
    try:
        (v,) = _load_all(args, [(args.a, "X")])
    except InputError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    q, mapping = quotient(v.lts, args.equivalence)
    title = f"{args.a} minimised modulo {args.equivalence.description}"
    drawing = Drawing.of_quotient(v, q, mapping)
    failed = _draw(args, [(drawing, Options(project=projection(args), title=title))])
    if failed is not None:
        return outcome.settle(failed)
    text = write_aut(q)
    if not args.output:
        sys.stdout.write(text)
        return ExitCode.OK
    try:
        with open(args.output, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as e:
        print(f"{args.output}: error: cannot write: {e}", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    return ExitCode.OK


_CODES = (ExitCode.OK, ExitCode.CHECK_FAILED, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED)

EQUIV = Subcommand(
    "equiv",
    "compare two behaviours (.aut, .dca or inline terms) modulo a bisimulation or trace equivalence",
    configure_equiv,
    run_equiv,
    _CODES,
)
REFINES = Subcommand(
    "refines",
    "check that IMPL refines SPEC in the traces, stable failures or failures-divergences model",
    configure_refines,
    run_refines,
    _CODES,
)
MINIMISE = Subcommand(
    "minimise",
    "minimise an LTS (.aut or .dca) modulo strong/branching/divergence-preserving bisimulation",
    configure_minimise,
    run_minimise,
    tuple(c for c in _CODES if c is not ExitCode.CHECK_FAILED),
)
