"""The notebook API: terms, LTSs and verdicts render themselves (the repr methods Jupyter
calls, called here without Jupyter)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from dcacli.notebook import term


def test_terms_and_verdicts_have_text() -> None:
    p = term("a , b")
    q = term("b , a")
    assert p._repr_markdown_().startswith("`a , b` — **a , b**:")
    v = p.equiv(q)
    assert not v and v.trace == ["start(main)", "start(a)"]
    assert "not equivalent (branching bisimulation)" in v._repr_markdown_()
    assert p.lts.hide("start(*)").equiv(q.lts.hide("start(*)"))
    assert p.equiv(q, "weak-trace").result.equivalent is False
    r = term("a ; b", may_fail="a").refines(term("a : b", may_fail="a"), model="T")
    assert not r and "does not refine" in r._repr_markdown_()


def test_objects_render_as_svg_and_html() -> None:
    p = term("a ; b", may_fail="a")
    for svg in (p._repr_svg_(), p.lts.collapse().at(1)._repr_svg_(), p.lts.minimise()._repr_svg_()):
        assert ET.fromstring(svg).tag.endswith("svg")
    v = p.equiv(term("a : b", may_fail="a"))
    html = v._repr_html_()
    assert html.startswith("<div><p>") and "<svg" in html
    assert ET.fromstring(v._repr_svg_()).tag.endswith("svg")
