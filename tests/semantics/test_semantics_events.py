"""Controller events (§4.3) and data flow (§4.4)."""

from __future__ import annotations

from tests.support.builders import chain_end, chains, event, first_stable, lts_of, spec_text


def events_at(text: str) -> set[str]:
    lts = lts_of(text)
    return {c[0] for c in chains(lts)[first_stable(lts)]}


def test_terminates_can_do_done_only() -> None:
    assert events_at(spec_text("a", a="terminates;")) == {"done(a)"}


def test_may_terminate_can_do_done() -> None:
    assert events_at(spec_text("a", a="may terminate;")) == {"done(a)"}


def test_runs_forever_never_does_done() -> None:
    lts = lts_of(spec_text("a", a="runs forever;"))
    s = first_stable(lts)
    assert lts.out[s] == () and lts.states[s].enabled == frozenset()
    assert lts.states[s].running == {"main", "main.a"}


def test_fail_iff_may_fail() -> None:
    assert events_at(spec_text("a", a="runs forever; may fail;")) == {"fail(a)"}
    assert events_at(spec_text("a", a="may fail;")) == {"done(a)", "fail(a)"}


def test_events_are_ordered_by_instance_then_done_before_fail() -> None:
    lts = lts_of(spec_text("b , a", a="may fail;", b="may fail;"))
    first = [c[0] for c in chains(lts)[first_stable(lts)]]
    # instances in declaration (pre-)order: a is declared first in spec_text.
    assert first == ["done(a)", "fail(a)", "done(b)", "fail(b)"]


PRODUCER_CONSUMER = """
controller P(h) { outputs Out; runs forever; }
controller Q(h) { inputs In; needs In; }
process main() {
    instantiated_processes { p instof P("h"); q instof Q("h"); }
    internal_connections(p, l1) { p, Out -> q, In; }
    internal_event_actions { TERM }
}
"""


def test_needed_input_fed_through_an_active_connection_set_enables_done() -> None:
    lts = lts_of(PRODUCER_CONSUMER.replace("TERM", "p[l1] # q"))
    s = first_stable(lts)
    info = lts.states[s]
    assert info.fed == {"main.q.In"}
    assert info.enabled == {"main.q"} and info.blocked == frozenset()
    assert chains(lts)[s] == [["done(q)", "stop(p)", "done(main)"]]


def test_set_not_named_by_the_leaf_is_inactive_so_the_consumer_is_blocked() -> None:
    lts = lts_of(PRODUCER_CONSUMER.replace("TERM", "p # q"))
    s = first_stable(lts)
    info = lts.states[s]
    assert info.fed == frozenset() and info.blocked == {"main.q"} and info.enabled == frozenset()
    assert lts.out[s] == ()  # runs forever, no fail: nothing can happen (a deadlock)


def test_input_unfed_once_the_source_controller_has_ended() -> None:
    text = """
    controller O(h) { runs forever; }
    controller P(h) { outputs Out; }
    controller Q(h) { inputs In; needs In; }
    process main() {
        instantiated_processes { o instof O("h"); p instof P("h"); q instof Q("h"); }
        internal_connections(o, l1) { p, Out -> q, In; }
        internal_event_actions { o[l1] , (p , q) }
    }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    assert lts.states[s0].fed == {"main.q.In"}
    s1 = chain_end(lts, event(lts, s0, "done(p)"))
    # o still runs (the set is active), but its source p does not: q is blocked.
    assert lts.states[s1].fed == frozenset() and lts.states[s1].blocked == {"main.q"}


def test_connection_set_inactive_once_its_owner_has_ended() -> None:
    text = """
    controller O(h) { }
    controller P(h) { outputs Out; runs forever; }
    controller Q(h) { inputs In; needs In; }
    process main() {
        instantiated_processes { o instof O("h"); p instof P("h"); q instof Q("h"); }
        internal_connections(o, l1) { p, Out -> q, In; }
        internal_event_actions { (o[l1] , p) # q }
    }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    assert lts.states[s0].enabled == {"main.o", "main.q"}
    s1 = chain_end(lts, event(lts, s0, "done(o)"))
    assert lts.states[s1].fed == frozenset() and lts.states[s1].blocked == {"main.q"}


def test_input_fed_through_an_exported_port_of_a_group() -> None:
    text = """
    controller P(h) { outputs Out; runs forever; }
    controller Q(h) { inputs In; needs In; }
    process Src() {
        instantiated_processes { p instof P("h"); }
        external_io { Out = p, Out; }
        internal_event_actions { p }
    }
    process main() {
        instantiated_processes { s instof Src(); q instof Q("h"); }
        internal_connections(s, l1) { s, Out -> q, In; }
        internal_event_actions { s[l1] # q }
    }
    """
    lts = lts_of(text)
    s0 = first_stable(lts)
    assert lts.states[s0].fed == {"main.q.In"}
    assert chains(lts)[s0] == [["done(q)", "stop(s.p)", "stop(s)", "done(main)"]]


def test_several_needed_inputs_must_all_be_fed() -> None:
    text = """
    controller P(h) { outputs Out; runs forever; }
    controller Q(h) { inputs A, B; needs A, B; }
    process main() {
        instantiated_processes { p instof P("h"); r instof P("h"); q instof Q("h"); }
        internal_connections(p, l1) { p, Out -> q, A; }
        internal_connections(r, l1) { r, Out -> q, B; }
        internal_event_actions { TERM }
    }
    """
    both = lts_of(text.replace("TERM", "(p[l1] , r[l1]) # q"))
    assert both.states[first_stable(both)].enabled == {"main.q"}
    one = lts_of(text.replace("TERM", "(p[l1] , r) # q"))
    s = first_stable(one)
    assert one.states[s].fed == {"main.q.A"} and one.states[s].blocked == {"main.q"}

