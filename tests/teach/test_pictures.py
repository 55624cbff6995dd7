"""Pictures: SVG drawn by Graphviz from ``dca-check``, ``dca equiv``, ``dca refines`` and
``dca minimise``, parsed back: states labelled with their running sets, controller events
styled apart, the counterexample marked, a clear error without ``dot``."""

from __future__ import annotations

import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from dcaverify.abstraction import View, view
from dcaverify.draw import Drawing, Options, PictureError, render, to_dot
from dcaverify.draw.dot import MARK, WORLD
from dcaverify.equiv import Behaviours, load
from tests.teach.teach_helpers import dca

SVG = "{http://www.w3.org/2000/svg}"


def _svg(path: Path) -> ET.Element:
    return ET.parse(path).getroot()


def _nodes(root: ET.Element) -> dict[str, list[str]]:
    """Graphviz node title -> the lines of its label."""
    out: dict[str, list[str]] = {}
    for g in root.iter(f"{SVG}g"):
        if g.get("class") == "node":
            title = g.find(f"{SVG}title")
            assert title is not None and title.text is not None
            out[title.text] = [t.text or "" for t in g.iter(f"{SVG}text")]
    return out


def _edges(root: ET.Element) -> list[tuple[str, str]]:
    """(label text, stroke colour) of every edge."""
    out: list[tuple[str, str]] = []
    for g in root.iter(f"{SVG}g"):
        if g.get("class") == "edge":
            path = g.find(f"{SVG}path")
            text = " ".join(t.text or "" for t in g.iter(f"{SVG}text"))
            out.append((text, (path.get("stroke") if path is not None else "") or ""))
    return out


def _op() -> Drawing:
    op = load("a ; (b , c)", "A", Behaviours(), 10_000)
    assert op.lts is not None
    return Drawing.of(view(op.lts, View.EXACT, op.name))


def test_states_show_running_sets_and_events_are_styled_apart() -> None:
    dot = to_dot(_op(), Options(title="t"))
    assert '"2\\n{a}"' in dot and "{b, c}" in dot and "peripheries=2" in dot
    assert f'color="{WORLD}"' in dot


def test_check_draws_the_lts_with_running_sets(tmp_path: Path) -> None:
    spec = tmp_path / "s.dca"
    spec.write_text(
        "controller C(h) { terminates; }\n"
        "process main() {\n"
        '    instantiated_processes { a instof C("h"); b instof C("h"); }\n'
        "    internal_event_actions { a , b }\n}\n"
    )
    svg, png = tmp_path / "s.svg", tmp_path / "s.png"
    code = dca("check", str(spec), "--svg", str(svg), "--png", str(png))[0]
    assert code == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    labels = [" ".join(v) for v in _nodes(_svg(svg)).values()]
    assert any("{a, b}" in x for x in labels) and any("idle" in x for x in labels)
    assert any(x.endswith("done") for x in labels)
    edges = _edges(_svg(svg))
    assert ("done(a)", WORLD) in edges and any(t == "start(a)" and c != WORLD for t, c in edges)
    # Collapsed and projected: only stable states, only b in the running sets.
    code = dca("check", str(spec), "--svg", str(svg), "--collapse", "--project", "b")[0]
    labels = [" ".join(v) for v in _nodes(_svg(svg)).values()]
    assert code == 0 and any("{b}" in x for x in labels) and not any("a" in x.split() for x in labels)
    assert all(t != "start(a)" for t, _c in _edges(_svg(svg)))


def test_equiv_draws_both_sides_with_the_trace_marked(tmp_path: Path) -> None:
    svg = tmp_path / "e.svg"
    code, out, _ = dca("equiv", "a , b", "b , a", "--svg", str(svg))
    assert code == 1 and "start(a)" in out
    root = _svg(svg)
    clusters = [g for g in root.iter(f"{SVG}g") if g.get("class") == "cluster"]
    titles = sorted(" ".join(t.text or "" for t in c.iter(f"{SVG}text")) for c in clusters)
    assert titles == ["A: a , b", "B: b , a"]
    marked = [t for t, c in _edges(root) if c == MARK]
    # A does start(main), start(a); B can follow only start(main).
    assert sorted(marked) == ["start(a)", "start(main)", "start(main)"]


def test_refines_and_minimise_draw(tmp_path: Path) -> None:
    svg = tmp_path / "r.svg"
    code = dca("refines", "a ; b", "a : b", "--may-fail", "a", "--model", "T", "--svg", str(svg))[0]
    assert code == 1 and _nodes(_svg(svg))
    code, out, _ = dca("minimise", "a , b", "--view", "events", "--svg", str(svg))
    assert code == 0 and out.startswith("des (0, 5, 5)")
    labels = [" ".join(v) for v in _nodes(_svg(svg)).values()]
    assert any("{b}" in x for x in labels) and any("{a}" in x for x in labels)


def test_a_highlighted_state_is_filled() -> None:
    dot = to_dot(_op(), Options(highlight=2))
    line = next(ln for ln in dot.splitlines() if ln.strip().startswith("s2 "))
    assert "fillcolor" in line


def test_missing_dot_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(shutil, "which", lambda _name: None)
    with pytest.raises(PictureError, match="apt-get install graphviz"):
        render("digraph {}", "svg")
    code, _, err = dca("equiv", "a", "a", "--svg", str(tmp_path / "x.svg"))
    assert code == 2 and "Graphviz's `dot` is not installed" in err and "Traceback" not in err
