"""Helpers shared by the SPIN tests: load a spec, and compare SPIN's report with our LTS."""

from __future__ import annotations

from dcaverify.checks.deadlock import check_deadlock, deadlock_states
from dcaverify.spin import SpinResult
from dcaverify.verdict import Status
from semantics.diagnostics import render
from semantics.frontend import load_text
from semantics.lts import Lts
from semantics.model import Model


def model_of(text: str) -> Model:
    res = load_text(text)
    if not res.ok or res.model is None:
        msgs = "\n".join(render(d, res.source(d.span.file)) for d in res.diagnostics)
        raise AssertionError(f"spec does not elaborate:\n{msgs}\n---\n{text}")
    return res.model


def walk(lts: Lts, labels: list[str]) -> int | None:
    """Follow ``labels`` from the initial state; the state reached, or None if some label is
    not a transition there (the LTS has at most one transition per label and state)."""
    cur = lts.initial
    for lab in labels:
        nxt = [lts.transitions[t].dst for t in lts.out[cur] if str(lts.transitions[t].label) == lab]
        if len(nxt) != 1:
            return None
        cur = nxt[0]
    return cur


def diverges(lts: Lts) -> bool:
    """Whether some reaction of ``lts`` never ends: a chain (non-stable) state from which
    the chain comes back to itself (each chain state has exactly one successor)."""
    states = lts.states
    for s0, info in enumerate(states):
        if info.stable or s0 == lts.initial:
            continue
        seen = {s0}
        s = s0
        while not states[s].stable or s == lts.initial:
            (t,) = lts.out[s]
            s = lts.transitions[t].dst
            if s in seen:
                return True
            seen.add(s)
    return False


def compare_divergent(text: str, spin: SpinResult) -> list[str]:
    """A spec whose LTS has a reaction that never ends (:func:`diverges`): SPIN, run to its
    first error, must stop at the export's assertion on a reaction that restarts for ever.
    (Deadlocks are not compared there: SPIN stops at the first error.)"""
    problems: list[str] = []
    if not spin.assertion_violated:
        problems.append(f"SPIN did not report the divergent reaction:\n{spin.raw_output[:2000]}")
    return [f"{p}\n--- spec:\n{text}" for p in problems]


def compare(text: str, spin: SpinResult, model: Model, lts: Lts) -> list[str]:
    """Every disagreement between SPIN (run with ``max_errors=0``) and us on one spec.

    * SPIN finds an invalid end state exactly when ``check_deadlock`` fails;
    * SPIN's errors are exactly our deadlocked states, one each;
    * SPIN stores ``1 + stable configurations + deadlocks`` states (the idle initial
      state, each stable configuration, each deadlock once more at its ``false``);
    * SPIN's first error trail, as §3 labels, is a path of our LTS to one of our deadlocks.
    """
    problems: list[str] = []
    dead = deadlock_states(model, lts)
    verdict = any(r.status is Status.FAIL for r in check_deadlock(model, lts))
    if verdict != bool(dead):
        problems.append(f"check_deadlock says {verdict} but deadlock_states finds {len(dead)}")
    if not spin.complete or spin.assertion_violated:
        problems.append(f"SPIN did not finish cleanly (stopped: {spin.stopped}):\n{spin.raw_output[:2000]}")
    if spin.invalid_end_state != verdict:
        problems.append(f"SPIN invalid end state: {spin.invalid_end_state}, our deadlock verdict: {verdict}")
    if spin.errors != len(dead):
        problems.append(f"SPIN errors {spin.errors} != our deadlocked states {len(dead)}")
    stable = sum(1 for s in lts.states if s.stable)
    if spin.states_stored != 1 + stable + len(dead):
        problems.append(
            f"SPIN stored {spin.states_stored} states; expected 1 + {stable} stable + {len(dead)} deadlocks"
        )
    if dead:
        if spin.trail is None:
            problems.append("SPIN reported an error but gave no trail")
        else:
            end = walk(lts, spin.trail)
            if end is None:
                problems.append(f"SPIN's trail is not a trace of our LTS: {spin.trail}")
            elif end not in dead:
                problems.append(f"SPIN's trail ends in state {end}, not one of our deadlocks: {spin.trail}")
    return [f"{p}\n--- spec:\n{text}" for p in problems]
