"""The configuration representation (``semantics.terms``): layout tables and canonical vectors."""

from __future__ import annotations

import pytest

from semantics.rules import Reactor
from semantics.terms import K_CTRL, K_DIS, K_GROUP, K_PAR, RUNNING, build_layout
from tests.support.builders import chain_end, event, first_stable, lts_of, model_of, spec_text


def test_layout_regions_are_preorder_and_subtrees_contiguous() -> None:
    text = """
    controller T(h) { }
    process G() { instantiated_processes { x instof T("h"); y instof T("h"); }
                  internal_event_actions { x , y } }
    process main() { instantiated_processes { g instof G(); k instof T("h"); }
                     internal_event_actions { k # g } }
    """
    lay = build_layout(model_of(text), "main")
    # node 0: the root leaf; main's region: (k # g), k, g; G's region: (x , y), x, y
    assert lay.kind == (K_GROUP, K_DIS, K_CTRL, K_GROUP, K_PAR, K_CTRL, K_CTRL)
    assert lay.end[1] == 4 and lay.end[4] == 7
    g = lay.instances.index("main.g")
    assert lay.up[2] == 1 and lay.up[1] == -1 and lay.owner[1] == 0 and lay.owner[4] == g
    assert lay.term_root[g] == 4 and lay.inst_leaves[g] == (3,)
    assert lay.instances[lay.owner[4]] == "main.g"


def test_unused_group_instances_get_no_region() -> None:
    text = """
    controller T(h) { }
    process G() { instantiated_processes { x instof T("h"); } internal_event_actions { x } }
    process main() { instantiated_processes { g instof G(); k instof T("h"); } internal_event_actions { k } }
    """
    lay = build_layout(model_of(text), "main")
    assert lay.term_root[lay.instances.index("main.g")] == -1 and lay.size == 2


def test_long_associative_chains_are_laid_out_balanced() -> None:
    n = 1024
    names = [f"a{i}" for i in range(n)]
    m = model_of(spec_text(" , ".join(names), **{x: "" for x in names}))
    lay = build_layout(m, "main")
    assert lay.depth <= 13
    # leaves stay in source order
    assert [lay.instances[lay.inst[x]] for x in lay.leaves[1:]] == [f"main.{x}" for x in names]


def test_disabling_chains_keep_their_nesting() -> None:
    names = [f"a{i}" for i in range(40)]
    m = model_of(spec_text(" # ".join(names), **{x: "" for x in names}))
    assert build_layout(m, "main").depth == 41


def test_ended_subtrees_are_reset_so_equal_futures_share_a_state() -> None:
    # Whichever side of `#` wins, c then runs alone: one stable state, not two.
    lts = lts_of(spec_text("(a # b) ; c", a="", b="may terminate;", c=""))
    s0 = first_stable(lts)
    assert chain_end(lts, event(lts, s0, "done(a)")) == chain_end(lts, event(lts, s0, "done(b)"))


def test_reactor_reports_running_instances_and_fed_ports() -> None:
    text = """
    controller P(h) { outputs Out; runs forever; }
    controller Q(h) { inputs In; needs In; }
    process main() {
        instantiated_processes { p instof P("h"); q instof Q("h"); }
        internal_connections(p, l1) { p, Out -> q, In; }
        internal_event_actions { p[l1] # q }
    }
    """
    lay = build_layout(model_of(text), "main")
    r = Reactor(lay)
    cfg = r.initial()
    assert [lay.instances[i] for i in lay.running(cfg)] == ["main", "main.p", "main.q"]
    assert lay.fed(cfg) == {"main.q.In"}
    assert cfg[0] == RUNNING and "main=running" in lay.describe(cfg)
    after = r.event(cfg, lay.instances.index("main.q"), ok=True)
    assert [k.value for k, _, _ in r.labels] == ["stop", "done"]
    assert after[0] != RUNNING and lay.running(after) == [] and lay.fed(after) == frozenset()


@pytest.mark.parametrize("root", ["main.p", "zzz"])
def test_layout_rejects_a_root_that_is_not_a_group(root: str) -> None:
    m = model_of(spec_text("p", p=""))
    with pytest.raises(ValueError):
        build_layout(m, root)
