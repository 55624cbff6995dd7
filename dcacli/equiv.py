"""``dca equiv A B`` and ``dca minimise X``: behaviours compared or minimised modulo bisimulation.

The operands (``.aut`` files, ``.dca`` specs, inline terms) and the behaviour options of
inline terms are those of :mod:`dcaverify.equiv`. ``dca equiv`` prints the verdict and,
when the two differ, a distinguishing trace: exit 0 equivalent, 1 not equivalent, 2 bad
input (located errors, no traceback). ``dca minimise`` writes the quotient as an ``.aut``
file (``-o FILE``, default stdout): exit 0 written, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.options import add_max_states
from dcacli.registry import Subcommand
from dcaverify.equiv import Behaviours, InputError, check_names_used, load_operand
from dcaverify.formats import write_aut
from dcaverify.minimise import Equivalence, EquivResult, equivalent, minimise

__all__ = ["EQUIV", "MINIMISE", "report"]

_WHAT = 'an .aut file, a .dca spec, or a term such as "a ; b"'


def _equivalence(text: str) -> Equivalence:
    try:
        return Equivalence.parse(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--equivalence",
        "-e",
        type=_equivalence,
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
    add_max_states(p, 200_000, "state limit of each exploration")


def configure_equiv(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="A", help=_WHAT)
    p.add_argument("b", metavar="B", help="the same, for the other side")
    _common(p)
    p.epilog = f'example: dca equiv "a, b" "b, a" --may-fail a\n\n{p.epilog or ""}'


def configure_minimise(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="X", help=_WHAT)
    p.add_argument("-o", "--output", metavar="FILE", help="write the .aut here (default: stdout)")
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


def run_equiv(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca equiv A B``."""
    try:
        b = behaviours(args)
        check_names_used(b, [args.a, args.b])
        lts_a = load_operand(args.a, "A", b, args.max_states)
        lts_b = load_operand(args.b, "B", b, args.max_states)
    except InputError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    result = equivalent(lts_a, lts_b, args.equivalence, names=("A", "B"))
    outcome.settle(ExitCode.OK if result.equivalent else ExitCode.CHECK_FAILED)
    report(result, args.a, args.b, sys.stdout)
    return outcome.code


def run_minimise(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca minimise X [-o FILE]``."""
    try:
        b = behaviours(args)
        check_names_used(b, [args.a])
        lts = load_operand(args.a, "X", b, args.max_states)
    except InputError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    text = write_aut(minimise(lts, args.equivalence))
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
    "compare two LTSs (.aut files) or two inline terms modulo strong/branching bisimulation",
    configure_equiv,
    run_equiv,
    _CODES,
)
MINIMISE = Subcommand(
    "minimise",
    "minimise an LTS (.aut or .dca) modulo strong/branching/divergence-preserving bisimulation",
    configure_minimise,
    run_minimise,
    tuple(c for c in _CODES if c is not ExitCode.CHECK_FAILED),
)
