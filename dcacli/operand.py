"""A spec or an inline term on the command line: the one way commands read either.

``dca-check``, ``dca show``, ``dca sim`` and ``dca prove`` take ``SPEC|TERM`` (``dca equiv``,
``refines`` and ``minimise`` read theirs through :mod:`dcaverify.equiv`, which uses the same
:mod:`semantics.inline`): an operand that names an existing file, or ends in ``.dca``, is a
spec; anything else is an inline term, with the suffixes of :mod:`semantics.inline` and the
behaviour options added here (:func:`add_behaviour_arguments`). :func:`load_operand` gives a
:class:`~semantics.frontend.FrontendResult` either way, so bad input is the front end's
located diagnostics.
"""

from __future__ import annotations

import argparse
import os
import sys

from dcacli.spec import load_spec
from semantics.diagnostics import render
from semantics.frontend import FrontendResult
from semantics.inline import SUFFIXES, Behaviours, is_inline, load_inline, names_of
from semantics.model import Model

__all__ = [
    "BehaviourError",
    "add_behaviour_arguments",
    "behaviours_of",
    "is_term",
    "load_operand",
    "model_of",
    "suffix_help",
]


class BehaviourError(Exception):
    """The behaviour options contradict each other (the message is ready to print)."""


def suffix_help() -> str:
    """The suffix table for a ``--help`` epilog."""
    rows = [f"  {(('a' + s) if s else 'a'):<6} {what}" for s, what in SUFFIXES]
    return (
        "inline terms: a term instead of a spec (e.g. 'a , b? ; c!'); each name is a controller that\n"
        + "\n".join(rows)
    )


def add_behaviour_arguments(p: argparse.ArgumentParser) -> None:
    """``--terminates``, ``--may-terminate``, ``--forever``, ``--may-fail`` (for inline terms)."""
    g = p.add_argument_group("behaviour of an inline term's names (besides their suffixes)")
    for flags, what in (
        (("--terminates",), "controllers that terminate (the default)"),
        (("--may-terminate",), "controllers that may terminate (as suffix ?)"),
        (("--forever", "--runs-forever"), "controllers that run forever (as suffix ~)"),
        (("--may-fail",), "controllers that may fail (as suffix !)"),
    ):
        g.add_argument(*flags, default="", metavar="NAMES", help=f"{what}; comma-separated names")


def _names(value: str) -> frozenset[str]:
    return frozenset(n.strip() for n in value.split(",") if n.strip())


def behaviours_of(args: argparse.Namespace) -> Behaviours:
    """The behaviour options; :class:`BehaviourError` for a name given two termination clauses."""
    b = Behaviours(
        may_terminate=_names(getattr(args, "may_terminate", "")),
        forever=_names(getattr(args, "forever", "")),
        may_fail=_names(getattr(args, "may_fail", "")),
        terminates=_names(getattr(args, "terminates", "")),
    )
    clash = (b.terminates & b.forever) | (b.terminates & b.may_terminate) | (b.forever & b.may_terminate)
    if clash:
        raise BehaviourError(
            f"error: {', '.join(sorted(clash))} given two termination clauses; "
            "give each name at most one of --terminates, --may-terminate, --forever"
        )
    return b


def is_term(operand: str) -> bool:
    """Whether ``operand`` is an inline term rather than a spec file."""
    return is_inline(operand, os.path.exists(operand))


def load_operand(operand: str, behaviours: Behaviours | None = None, file: str = "<term>") -> FrontendResult:
    """The front end's result for a spec file or an inline term (named ``file``)."""
    if is_term(operand):
        if behaviours is not None and behaviours.named:
            unknown = sorted(behaviours.named - names_of([operand]))
            if unknown and names_of([operand]):
                raise BehaviourError(
                    f"error: {', '.join(unknown)} named in a behaviour option but not in the term; "
                    f"the term uses: {', '.join(sorted(names_of([operand])))}"
                )
        return load_inline(operand, file, behaviours)
    return load_spec(operand)


def model_of(args: argparse.Namespace) -> Model | None:
    """The model of ``args.operand`` with ``args``' behaviour options, or ``None`` after
    printing to stderr why not (a behaviour option naming nothing in the term, or the front
    end's located diagnostics): the caller then ends with ``ExitCode.SPEC_ERRORS``."""
    try:
        result = load_operand(args.operand, behaviours_of(args))
    except BehaviourError as e:
        print(str(e), file=sys.stderr)
        return None
    if result.model is None:
        for d in result.errors:
            print(render(d, result.source), file=sys.stderr)
    return result.model
