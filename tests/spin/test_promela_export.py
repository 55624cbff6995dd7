"""The Promela export and the SPIN runner on small specs whose verdicts are known by hand.

Each spec is checked both ways: SPIN's report on the export against the verdict we
expect, and against our LTS (``spin_support.compare``: verdict, deadlocked states,
exact state count, trail).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest

from dcaverify.promela import PromelaError, export, to_promela
from dcaverify.spin import SpinError, SpinResult, SpinUnavailable, run_spin
from semantics.explore import explore
from semantics.frontend import load_file
from semantics.lts import Lts
from tests.spin.spin_support import compare, model_of

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def spec(term: str, connections: str = "", groups: str = "", **controllers: str) -> str:
    """`main` with one instance per keyword; its value is the controller's clauses."""
    decls = "\n".join(f"controller {n.capitalize()}(h) {{ {c} }}" for n, c in controllers.items())
    insts = " ".join(f'{n} instof {n.capitalize()}("h");' for n in controllers)
    return (
        f"{decls}\n{groups}\nprocess main() {{\n  instantiated_processes {{ {insts} }}\n"
        f"{connections}\n  internal_event_actions {{ {term} }}\n}}\n"
    )


FEED = "  internal_connections(p, l1) { p, Out -> c, In; }"


def check_both(text: str, tmp_path: Path, may_terminate_blocks: bool = True) -> tuple[SpinResult, Lts]:
    """SPIN on the export of ``text``; with the default reading of `may terminate`, also
    every agreement of ``spin_support.compare`` with our LTS."""
    model = model_of(text)
    lts = explore(model)
    pml = export(model, may_terminate_blocks=may_terminate_blocks).text
    res = run_spin(pml, workdir=tmp_path, max_errors=0)
    if may_terminate_blocks:
        problems = compare(text, res, model, lts)
        assert not problems, "\n\n".join(problems)
    return res, lts


def test_text_names_instances_and_is_accepted_by_spin(tmp_path: Path) -> None:
    text = spec("a ; b", a="terminates;", b="terminates; may fail;")
    pml = to_promela(model_of(text))
    assert "/* root main */" in pml
    assert "controller main.a" in pml and "controller main.b" in pml
    assert re.search(r"unsigned s\d+ : 2;", pml)
    assert "end_stable:" in pml
    res, _ = check_both(text, tmp_path)
    assert not res.invalid_end_state and res.errors == 0 and res.complete
    # 2 bits per node: the root, `;`, a, b fit in the smallest state vector pan makes.
    assert res.state_vector_bytes <= 16


def test_starved_consumer_is_an_invalid_end_state_with_our_trace(tmp_path: Path) -> None:
    text = spec("p[l1] ; c", FEED, p="outputs Out; terminates;", c="inputs In; terminates; needs In;")
    res, _ = check_both(text, tmp_path)
    assert res.invalid_end_state and res.errors == 1
    assert res.trail == ["start(main)", "start(main.p)", "done(main.p)", "start(main.c)"]


def test_fed_consumer_ends(tmp_path: Path) -> None:
    text = spec("p[l1] , c", FEED, p="outputs Out; runs forever;", c="inputs In; terminates; needs In;")
    res, _ = check_both(text, tmp_path)
    # c ends while fed; p runs for ever afterwards: non-termination, a valid end state.
    assert not res.invalid_end_state and res.errors == 0


def test_runs_forever_alone_is_not_a_deadlock(tmp_path: Path) -> None:
    res, _ = check_both(spec("r", r="runs forever;"), tmp_path)
    assert not res.invalid_end_state
    assert res.states_stored == 2  # the idle initial state and the one stable configuration


def test_a_failure_that_may_happen_is_an_enabled_event(tmp_path: Path) -> None:
    # c is starved but may fail, so it is not stuck: no deadlock.
    text = spec("c", c="inputs In; terminates; needs In; may fail;")
    res, _ = check_both(text, tmp_path)
    assert not res.invalid_end_state


def test_blocked_may_terminate_follows_the_flag(tmp_path: Path) -> None:
    text = spec("p[l1] ; c", FEED, p="outputs Out; terminates;", c="inputs In; may terminate; needs In;")
    res, _ = check_both(text, tmp_path)  # the default agrees with dcaverify.checks.deadlock
    assert res.invalid_end_state
    lenient, _ = check_both(text, tmp_path / "lenient", may_terminate_blocks=False)
    assert not lenient.invalid_end_state


def test_preemption_stops_the_loser_in_post_order(tmp_path: Path) -> None:
    groups = (
        "controller X(h) { runs forever; }\ncontroller Y(h) { terminates; }\n"
        "process G() { instantiated_processes { x instof X(\"h\"); y instof Y(\"h\"); } "
        "internal_event_actions { x , y } }\n"
    )
    text = groups + (
        "controller T(h) { terminates; }\n"
        "process main() { instantiated_processes { t instof T(\"h\"); g instof G(); } "
        "internal_event_actions { t # g } }\n"
    )
    res, _ = check_both(text, tmp_path)
    assert not res.invalid_end_state
    # done(t) aborts g: its running children are stopped before g itself (post-order).
    pml = export(model_of(text)).text
    i_x, i_y, i_g = (pml.index(f"LBL stop(main.g{s})") for s in (".x", ".y", ""))
    assert i_x < i_y < i_g


def test_groups_exports_and_recursion(tmp_path: Path) -> None:
    text = (
        "controller Src(h) { outputs Out; runs forever; }\n"
        "controller Snk(h) { inputs In; terminates; needs In; may fail; }\n"
        "controller Step(h) { terminates; may fail; }\n"
        "process Feeder() { instantiated_processes { s instof Src(\"h\"); } "
        "external_io { Out = s, Out; } internal_event_actions { s } }\n"
        "process Empty() { instantiated_processes { } internal_event_actions { } }\n"
        "process main() { instantiated_processes { f instof Feeder(); k instof Snk(\"h\"); "
        "e instof Empty(); st instof Step(\"h\"); }\n"
        "  internal_connections(f, l1) { f, Out -> k, In; }\n"
        "  internal_event_actions { (e ; st) :; (k # f[l1]) } }\n"
    )
    _, lts = check_both(text, tmp_path)
    assert lts.n_states > 5


def test_a_reaction_that_never_ends_is_an_assertion_not_a_hang(tmp_path: Path) -> None:
    text = (
        "process E() { instantiated_processes { } internal_event_actions { } }\n"
        "process main() { instantiated_processes { a instof E(); b instof E(); } "
        "internal_event_actions { a :; b } }\n"
    )
    exp = export(model_of(text))
    assert exp.divergent and "reacts for ever" in exp.divergent[0]
    assert "WARNING" in exp.text
    res = run_spin(exp.text, workdir=tmp_path, timeout_s=60)
    assert res.assertion_violated and res.complete


def test_unknown_root_is_rejected() -> None:
    with pytest.raises(PromelaError, match=r"unknown root 'nope'.*main"):
        export(model_of(spec("a", a="")), root="nope")


@pytest.mark.parametrize("name", ["tidy_up.dca", "compliant_motion.dca", "door_opening.dca"])
def test_paper_examples_agree(name: str, tmp_path: Path) -> None:
    text = (EXAMPLES / name).read_text()
    model = load_file(str(EXAMPLES / name)).model  # by path: door_opening.dca imports its declarations
    assert model is not None
    lts = explore(model)
    assert lts.complete
    res = run_spin(export(model).text, workdir=tmp_path, max_errors=0)
    problems = compare(text, res, model, lts)
    assert not problems, "\n\n".join(problems)


# ------------------------------------------------------------ the runner itself
def test_missing_spin_names_the_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    with pytest.raises(SpinUnavailable, match=r"apt-get install spin"):
        run_spin("active proctype p() { skip }")


def test_bad_promela_is_a_spin_error(tmp_path: Path) -> None:
    with pytest.raises(SpinError, match="spin -a rejected the model"):
        run_spin("this is not promela", workdir=tmp_path)


def test_depth_limit_is_reported(tmp_path: Path) -> None:
    text = "byte n; active proctype p() { do :: n < 200 -> n = n + 1 :: n == 200 -> break od }"
    res = run_spin(text, workdir=tmp_path, max_depth=50)
    assert not res.complete and res.stopped == "depth"


def test_timeout_stops_pan_and_keeps_its_counts(tmp_path: Path) -> None:
    # 2^32 states: pan cannot finish, so the timeout must stop it.
    text = (
        "byte a; byte b; byte c; byte e;\n"
        "active proctype p() { do :: a = a + 1 :: b = b + 1 :: c = c + 1 :: e = e + 1 od }"
    )
    t0 = time.perf_counter()
    res = run_spin(text, workdir=tmp_path, timeout_s=8, max_depth=1_000_000, memory_mb=512)
    assert time.perf_counter() - t0 < 40
    assert not res.complete and res.stopped in ("timeout", "memory")
    assert res.states_stored > 1000


def test_big_reactions_split_into_several_d_steps(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # SPIN bounds the size of one d_step; a big reaction runs as several inside one atomic
    # block, which must not change a single state or verdict. Force the split on small specs.
    import dcaverify.promela.reaction as reaction

    monkeypatch.setattr(reaction, "MAX_BRANCHES", 8)
    texts = [
        (EXAMPLES / "tidy_up.dca").read_text(),
        spec("(a # (b , a)) :; (c ; (a # c))", a="terminates; may fail;", b="runs forever; may fail;",
             c="inputs In; terminates; needs In;"),
    ]
    for i, text in enumerate(texts):
        model = model_of(text)
        pml = export(model).text
        assert pml.count("d_step") > 3
        res = run_spin(pml, workdir=tmp_path / str(i), max_errors=0)
        problems = compare(text, res, model, explore(model))
        assert not problems, "\n\n".join(problems)
