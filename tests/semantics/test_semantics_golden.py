"""Golden LTSs: small specs from the paper, every transition written out and checked by hand."""

from __future__ import annotations

from tests.support.builders import first_stable, lts_of, short

TIDY_UP_ONE = """
controller Timeout(h) { terminates; }
controller Find(h) { terminates; may fail; }
controller Place(h) { terminates; uses arm; }
process main() {
  instantiated_processes { timeout instof Timeout("r"); findA instof Find("r"); placeA instof Place("r"); }
  internal_event_actions { timeout # (findA : placeA) }
}
"""


def listing(text: str) -> list[tuple[int, str, int]]:
    return [(t.src, short(str(t.label)), t.dst) for t in lts_of(text).transitions]


def test_tidy_up_with_one_object() -> None:
    assert listing(TIDY_UP_ONE) == [
        (0, "start(main)", 1),
        (1, "start(timeout)", 2),
        (2, "start(findA)", 3),
        # stable 3: timeout and findA run
        (3, "done(timeout)", 4),
        (4, "stop(findA)", 5),
        (5, "done(main)", 6),  # final: done
        (3, "done(findA)", 7),
        (7, "start(placeA)", 8),
        (3, "fail(findA)", 9),  # `:` fails, so `#` ends with the right side's ✗
        (9, "stop(timeout)", 10),
        (10, "fail(main)", 11),  # final: failed
        # stable 8: timeout and placeA run
        (8, "done(timeout)", 12),
        (12, "stop(placeA)", 13),
        (13, "done(main)", 6),
        (8, "done(placeA)", 14),
        (14, "stop(timeout)", 15),
        (15, "done(main)", 6),
    ]
    lts = lts_of(TIDY_UP_ONE)
    assert [s for s, i in enumerate(lts.states) if i.stable] == [3, 6, 8, 11]


COMPLIANT_MOTION = """
controller ForceSensor(h) { outputs Out1; runs forever; }
controller CompliantCtrl(h) { inputs In1; outputs Out1; runs forever; }
controller Puma560(h) { inputs In1; runs forever; }
controller HitDetector(h) { inputs In1; terminates; needs In1; }
process CompliantMotion(host1, host2) {
    host(host1)
    instantiated_processes {
        forcedata instof ForceSensor(host1);
        compliant instof CompliantCtrl(host1);
        puma      instof Puma560(host2);
        hit       instof HitDetector(host1);
    }
    internal_connections(forcedata, lbl1) { forcedata, Out1 -> compliant, In1; forcedata, Out1 -> hit, In1; }
    internal_connections(compliant, lbl1) { compliant, Out1 -> puma, In1; }
    internal_event_actions { TERM }
}
"""


def test_compliant_motion_until_the_hit_detector_preempts_it() -> None:
    text = COMPLIANT_MOTION.replace("TERM", "hit # (forcedata[lbl1], compliant[lbl1], puma)")
    assert [lab for _, lab, _ in listing(text)] == [
        "start(CompliantMotion)",
        "start(CompliantMotion.hit)",
        "start(CompliantMotion.forcedata)",
        "start(CompliantMotion.compliant)",
        "start(CompliantMotion.puma)",
        "done(CompliantMotion.hit)",
        "stop(CompliantMotion.forcedata)",
        "stop(CompliantMotion.compliant)",
        "stop(CompliantMotion.puma)",
        "done(CompliantMotion)",
    ]
    lts = lts_of(text)
    info = lts.states[first_stable(lts)]
    assert info.fed == {f"CompliantMotion.{p}.In1" for p in ("compliant", "hit", "puma")}


def test_compliant_motion_without_the_force_data_set_is_stuck() -> None:
    text = COMPLIANT_MOTION.replace("TERM", "hit # (forcedata, compliant[lbl1], puma)")
    lts = lts_of(text)
    s = first_stable(lts)
    assert lts.out[s] == ()
    assert lts.states[s].blocked == {"CompliantMotion.hit"}
    assert lts.states[s].fed == {"CompliantMotion.puma.In1"}


def test_the_tidy_up_example_shows_both_endings_and_both_winners() -> None:
    from pathlib import Path

    from semantics.explore import explore
    from semantics.frontend import load_file
    from semantics.lts import RootStatus, Side

    path = Path(__file__).resolve().parents[2] / "examples" / "tidy_up.dca"
    res = load_file(str(path))
    assert res.model is not None
    lts = explore(res.model)
    assert lts.complete
    assert {s.root for s in lts.states if s.root.ended} == {RootStatus.DONE, RootStatus.FAILED}
    assert {p.winner for p in lts.preemptions} == {Side.LEFT, Side.RIGHT}
