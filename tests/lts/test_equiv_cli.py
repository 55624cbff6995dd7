"""`dca equiv`: verdicts, distinguishing traces, exit codes, and located errors."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from dcacli.main import dca_main
from dcaverify.formats import read_aut, write_aut
from tests.lts.lts_helpers import lts


def command(name: str, argv: list[str], out: io.StringIO, err: io.StringIO) -> int:
    """``dca NAME ARGV`` with its output in ``out`` and ``err``; usage errors return their code."""
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            return dca_main([name, *argv])
        except SystemExit as e:  # argparse's usage errors
            return int(e.code or 0)


def minimise_main(argv: list[str], out: io.StringIO, err: io.StringIO) -> int:
    return command("minimise", argv, out, err)


def run(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = command("equiv", list(argv), out, err)
    return code, out.getvalue(), err.getvalue()


def test_equal_terms_are_equivalent() -> None:
    code, out, _ = run("a ; (b , c)", "(a ; (b , c))")
    assert code == 0
    assert out == "equivalent (branching bisimulation)\n"


def test_associativity_holds_and_is_reported_with_the_equivalence_used() -> None:
    code, out, _ = run("(a ; b) ; c", "a ; (b ; c)", "--equivalence", "strong")
    assert (code, out) == (0, "equivalent (strong bisimulation)\n")


def test_commuted_terms_differ_in_the_order_of_starts() -> None:
    code, out, _ = run("a, b", "b, a")
    assert code == 1
    assert out.splitlines() == [
        "not equivalent (branching bisimulation)",
        "  A: a, b",
        "  B: b, a",
        "distinguishing trace:",
        "    1. start(main)",
        "    2. start(a)",
        "after start(main) (τ-steps aside), A can do start(a) and B cannot",
    ]


def test_sequence_and_conditional_differ_when_the_first_may_fail() -> None:
    code, out, _ = run("a ; b", "a : b", "--may-fail", "a")
    assert code == 1
    assert "    3. fail(a)" in out and "    4. fail(main)" in out
    assert "B can do fail(main) and A cannot" in out
    # ... and agree when it cannot fail
    assert run("a ; b", "a : b")[0] == 0


def test_behaviour_options_change_the_verdict() -> None:
    # c runs for ever: c # a can only end by a, c , a never ends
    assert run("c # a", "c , a", "--forever", "c")[0] == 1
    # with a failing, a : b may end without b ever starting; without, b always starts
    assert run("a : b", "a ; b", "--may-fail", "a")[0] == 1
    # a controller that runs for ever never lets `;` go on
    code, out, _ = run("c ; a", "c", "--forever", "c")
    assert code == 0, out


def test_aut_files_are_compared(tmp_path: Path) -> None:
    x = tmp_path / "x.aut"
    y = tmp_path / "y.aut"
    z = tmp_path / "z.aut"
    x.write_text(write_aut(lts((0, "a", 1), (1, "tau", 2), (2, "b", 3))))
    y.write_text(write_aut(lts((0, "a", 1), (1, "b", 2))))
    z.write_text(write_aut(lts((0, "a", 1), (1, "c", 2))))
    assert run(str(x), str(y))[0] == 0
    assert run(str(x), str(y), "-e", "strong")[0] == 1
    code, out, _ = run(str(y), str(z))
    assert code == 1 and "A can do b and B cannot" in out


def test_a_spec_file_and_an_inline_term(tmp_path: Path) -> None:
    spec = tmp_path / "s.dca"
    spec.write_text(
        "controller A(h) { may fail; }\ncontroller B(h) { terminates; }\n"
        'process main() { instantiated_processes { a instof A("h"); b instof B("h"); }\n'
        "  internal_event_actions { a ; b } }\n"
    )
    assert run(str(spec), "a ; b", "--may-fail", "a")[0] == 0
    assert run(str(spec), "a ; b")[0] == 1


def test_bad_input_exits_2_with_located_errors(tmp_path: Path) -> None:
    code, out, err = run("a ;", "b")
    assert code == 2 and out == ""
    assert err.startswith("<A>:1:4: error[E0102]")
    code, _, err = run("a", "b[l1]")
    assert code == 2 and err.startswith("<B>:1:3: error[E0303]")
    code, _, err = run("a", "a", "-e", "weak")
    assert code == 2 and "choose one of: strong, branching, divbranching" in err
    code, _, err = run("a", "b", "--may-fail", "zz")
    assert code == 2 and "zz named in a behaviour option but in neither term" in err
    code, _, err = run("a", "a", "--forever", "a", "--terminates", "a")
    assert code == 2 and "two termination clauses" in err
    code, _, err = run(str(tmp_path / "missing.aut"), "a")
    assert code == 2 and "cannot read" in err
    bad = tmp_path / "bad.aut"
    bad.write_text("des (0, 1, 2)\n(0, \"a\" 1)\n")
    code, _, err = run(str(bad), "a")
    assert code == 2 and err.startswith(f"{bad}:2:1: error[E0005]: bad transition")
    assert run("a", "a", "--max-states", "0")[0] == 2
    assert run("a")[0] == 2  # argparse: B missing


def test_state_limit_is_an_input_error() -> None:
    code, _, err = run("a , b , c , d", "a", "--max-states", "3")
    assert code == 2 and "more than 3 states" in err


def test_minimise_writes_the_quotient_as_aut(tmp_path: Path) -> None:
    out, err = io.StringIO(), io.StringIO()
    assert minimise_main(["a ; b", "--may-fail", "a"], out=out, err=err) == 0
    m = read_aut(out.getvalue())
    # done(a) and fail(a) lead to the same class: a ; b goes on with b either way
    assert m.n_states == 7 and (2, "done(a)", 3) in m.transitions and (2, "fail(a)", 3) in m.transitions
    target = tmp_path / "m.aut"
    assert minimise_main(["a ; b", "-o", str(target)], out=out, err=err) == 0
    assert len(read_aut(target.read_text()).transitions) == 6  # no fail(a) without --may-fail
    assert minimise_main(["a ;"], out=out, err=err) == 2
    assert minimise_main(["a", "-o", str(tmp_path / "no" / "dir.aut")], out=out, err=err) == 2
    assert "cannot write" in err.getvalue()


def test_a_spec_whose_root_is_not_main_compares_by_leaf_names(tmp_path: Path) -> None:
    spec = tmp_path / "cm.dca"
    spec.write_text(
        "controller S(h) { outputs Out; runs forever; }\n"
        "controller H(h) { inputs In; terminates; needs In; }\n"
        "process Compliant(h1) {\n"
        "  instantiated_processes { force instof S(h1); hit instof H(h1); }\n"
        "  internal_connections(force, l1) { force, Out -> hit, In; }\n"
        "  internal_event_actions { hit # force[l1] } }\n"
    )
    assert run(str(spec), "hit # force", "--forever", "force")[0] == 0
    code, out, _ = run(str(spec), "force # hit", "--forever", "force")
    assert code == 1 and "    2. start(force)" in out and "B can do start(force) and A cannot" in out
