"""``dca gen SPEC -o DIR`` / ``dca-gen SPEC -o DIR``: a verified spec -> a generated package.

The spec passes the gate first (:mod:`dcacli.gate`: errors, failing checks not accepted,
or an exploration stopped at the state limit refuse it); then the package is written
(:mod:`dcagen.generate`), with every verdict in its manifest. ``--check-only`` writes
nothing: exit 0 when ``DIR`` still holds exactly what the spec generates, 1 (listing the
differences) otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dcacli.exitcodes import ExitCode
from dcacli.gate import Admitted, add_gate_arguments, admit
from dcacli.guard import Outcome
from dcacli.registry import Subcommand
from dcagen.generate import GenerationError, SpecInfo, Verdict, check_package, render_package, write_package

__all__ = ["COMMAND", "run_gen"]


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="the .dca spec")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="directory of the generated package")
    add_gate_arguments(p)
    p.add_argument(
        "--check-only", action="store_true", help="verify DIR still matches the spec; write nothing"
    )


def _verdicts(ok: Admitted) -> list[Verdict]:
    return [
        Verdict(root, r.check.value, r.status.value, r.subject, ok.is_accepted(r))
        for root, results in ok.report.results.items()
        for r in results
    ]


def run_gen(args: argparse.Namespace, outcome: Outcome) -> int:
    """``dca gen`` / ``dca-gen`` with parsed arguments."""
    out, err = sys.stdout, sys.stderr
    ok = admit(args.spec, args.accept, args.max_states, err)
    if isinstance(ok, ExitCode):
        return outcome.settle(ok)
    text = ok.result.source(args.spec) or Path(args.spec).read_text(encoding="utf-8")
    spec = SpecInfo.of(args.spec, text, ok.result.sources)
    try:
        files = render_package(ok.model, spec, _verdicts(ok))
    except GenerationError as e:
        err.write(f"{args.spec}: cannot generate: {e}\n")
        return outcome.settle(ExitCode.SPEC_ERRORS)
    if args.check_only:
        problems = check_package(files, args.out)
        if problems:
            outcome.settle(ExitCode.CHECK_FAILED)
            for p in problems:
                err.write(p + "\n")
            err.write(f"{args.out}: stale: regenerate with dca-gen {args.spec} -o {args.out}\n")
            return outcome.code
        outcome.settle(ExitCode.OK)
        out.write(f"{args.out}: up to date with {args.spec} (sha256 {spec.sha256[:12]})\n")
        return outcome.code
    paths = write_package(files, args.out)
    n_sup = sum(1 for f in files if f.path.startswith("supervisors/") and not f.path.endswith("__init__.py"))
    out.write(
        f"{args.out}: wrote {len(paths)} files ({n_sup} supervisor module{'s' if n_sup != 1 else ''}, "
        f"skeletons.py, manifest.json) from {args.spec}\n"
    )
    return ExitCode.OK


COMMAND = Subcommand(
    "gen",
    "generate supervisors from a verified spec (as dca-gen)",
    configure,
    run_gen,
    (
        ExitCode.OK,
        ExitCode.CHECK_FAILED,
        ExitCode.SPEC_ERRORS,
        ExitCode.INTERNAL,
        ExitCode.INCONCLUSIVE,
        ExitCode.INTERRUPTED,
    ),
)
