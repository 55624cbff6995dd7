"""``dca equiv`` with the trace equivalences, ``dca refines``: exit codes, reports, bad input."""

from __future__ import annotations

from dcacli.exitcodes import ExitCode
from tests.teach.teach_helpers import dca


def test_equiv_accepts_every_equivalence() -> None:
    for eq in ("strong", "branching", "dpbranching", "trace", "weak-trace"):
        assert dca("equiv", "a ; b", "(a ; b)", "--eq", eq)[0] == ExitCode.OK
    code, out, _ = dca("equiv", "a , b", "b , a", "--eq", "weak-trace")
    assert code == ExitCode.CHECK_FAILED
    assert out.splitlines()[0] == "not equivalent (weak trace equivalence)"
    assert "after start(main) (τ-steps aside), A can do start(a) and B cannot" in out
    code, _, err = dca("equiv", "a", "a", "--eq", "bogus")
    assert code == ExitCode.SPEC_ERRORS and "trace, weak-trace" in err


def test_refines_reports_each_kind_of_counterexample() -> None:
    code, out, _ = dca("refines", "a : b", "a ; b", "--may-fail", "a", "--model", "T")
    assert code == ExitCode.CHECK_FAILED
    assert out.splitlines()[:4] == ["IMPL does not refine SPEC (traces)", "  SPEC: a : b", "  IMPL: a ; b",
                                    "counterexample (trace):"]
    code, out, _ = dca("refines", "a", "a # b", "--forever", "b", "--model", "F")
    assert code == ExitCode.CHECK_FAILED and "  refuses {done(a)}" in out
    events = ("--model", "F", "--view", "events")
    assert dca("refines", "a", "a # b", "--forever", "b", *events)[0] == ExitCode.OK
    assert dca("refines", "a , b", "a , b")[0] == ExitCode.OK


def test_refines_sees_divergence_in_fd_only(tmp_path) -> None:  # type: ignore[no-untyped-def]
    spec, impl = tmp_path / "s.aut", tmp_path / "i.aut"
    spec.write_text('des (0, 1, 2)\n(0,"done(a)",1)\n')
    impl.write_text('des (0, 2, 2)\n(0,"done(a)",1)\n(1,"tau",1)\n')
    assert dca("refines", str(spec), str(impl), "--model", "F")[0] == ExitCode.OK
    code, out, _ = dca("refines", str(spec), str(impl))
    assert code == ExitCode.CHECK_FAILED
    assert "counterexample (trace, then divergence):" in out and "  diverges (internal steps for ever)" in out


def test_bad_input_exits_2() -> None:
    assert dca("refines", "a ;", "a")[0] == ExitCode.SPEC_ERRORS
    assert dca("refines", "a", "a", "--model", "X")[0] == ExitCode.SPEC_ERRORS
    code, _, err = dca("equiv", "a", "a", "--rename", "nonsense")
    assert code == ExitCode.SPEC_ERRORS and "write FROM=TO" in err
    assert dca("minimise", "a", "--eq", "trace")[0] == ExitCode.SPEC_ERRORS
