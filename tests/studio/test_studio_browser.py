"""The studio in a real browser (headless Chromium, driven over the DevTools protocol):
exercise 7.4 of the course clicked through, each step's page compared with the LTS the
explorer gives; live diagnostics at their place; equivalence; a screenshot checked.

The screenshot of the last step is written to ``$DCA_STUDIO_SHOT`` when that is set (to
look at it)."""

from __future__ import annotations

import os
import struct
import urllib.parse
import zlib
from pathlib import Path

import pytest

from tests.studio.cdp import Browser
from tests.studio.studio_helpers import follow, served, term_lts, world_events

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

EXERCISE = "(ring :; snooze) # getup"  # docs/course/07-recurrence.md, exercise 7.4
WIDTH, HEIGHT = 1280, 900

IDLE = "document.body.dataset.busy === '0' && window.studio.snapshot !== null"

PAGE_STATE = """(() => ({
  where: document.getElementById('where').textContent,
  state: Number(document.getElementById('lts').dataset.state),
  events: [...document.querySelectorAll('#events button')].map(b => b.dataset.label),
  current: [...document.querySelectorAll('#lts g.node.current title')].map(t => t.textContent),
  highlighted: [...document.querySelectorAll('#lts g.node')].filter(
      g => [...g.querySelectorAll('path,polygon')].some(p => p.getAttribute('fill') === '#ffe680'))
      .map(g => g.querySelector('title').textContent),
  steps: [...document.querySelectorAll('#reaction li .label')].map(s => s.textContent),
  trace: window.studio.snapshot.trace,
  tree: [...document.querySelectorAll('#tree .node')].map(n => n.textContent + ':' + n.dataset.status),
  undo: !document.getElementById('undo').disabled,
}))()"""


def _png_facts(png: bytes) -> tuple[int, int, int]:
    """Width, height and the number of distinct byte values of the image data."""
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", png[16:24])
    at, data = 8, b""
    while at < len(png):
        (length,) = struct.unpack(">I", png[at : at + 4])
        kind = png[at + 4 : at + 8]
        if kind == b"IDAT":
            data += png[at + 8 : at + 8 + length]
        at += 12 + length
    return width, height, len(set(zlib.decompress(data)))


def _click(b: Browser, label: str) -> dict:  # type: ignore[type-arg]
    n = b.evaluate("window.studio.snapshot.depth")
    b.evaluate(f"document.querySelector('#events button[data-label=\"{label}\"]').click()")
    b.wait_for(f"{IDLE} && window.studio.snapshot.depth === {n + 1}")
    page: dict = b.evaluate(PAGE_STATE)  # type: ignore[type-arg]
    return page


def _agrees_with_lts(page: dict, lts) -> None:  # type: ignore[no-untyped-def, type-arg]
    state = follow(lts, page["trace"])
    assert page["state"] == state
    assert page["where"].startswith(f"state {state}")
    assert sorted(page["events"]) == sorted(world_events(lts, state))
    assert page["current"] == [f"s{state}"] and page["highlighted"] == [f"s{state}"]


def test_clicking_through_an_exercise_follows_the_lts(tmp_path: Path) -> None:
    lts = term_lts(EXERCISE)
    with served() as server, Browser(WIDTH, HEIGHT) as b:
        b.open(server.url + "?" + urllib.parse.urlencode({"term": EXERCISE}))
        b.wait_for(IDLE)
        page = b.evaluate(PAGE_STATE)
        _agrees_with_lts(page, lts)
        assert page["events"] == ["done(ring)", "done(getup)"] and not page["undo"]
        assert "ring:running" in page["tree"] and "snooze:idle" in page["tree"]

        page = _click(b, "done(ring)")
        _agrees_with_lts(page, lts)
        assert page["steps"] == ["done(ring)", "start(snooze)"]
        assert "ring:ok" in page["tree"] and "snooze:running" in page["tree"] and page["undo"]

        page = _click(b, "done(getup)")
        _agrees_with_lts(page, lts)
        assert page["steps"][:2] == ["done(getup)", "stop(snooze)"] and page["steps"][-1] == "done(main)"
        assert page["events"] == [] and "ended done(main)" in page["where"]
        shot = b.screenshot()

        b.evaluate("document.getElementById('undo').click()")
        b.wait_for(f"{IDLE} && window.studio.snapshot.depth === 1")
        _agrees_with_lts(b.evaluate(PAGE_STATE), lts)

        # Live diagnostics: an edit is checked as it is typed, the error shown at its place.
        b.evaluate("(() => { const s = document.getElementById('source'); s.value = 'ring ,\\n; getup';"
                   " s.dispatchEvent(new Event('input')); })()")
        b.wait_for("document.querySelector('#diagnostics .diag.error') !== null")
        diag = b.evaluate("(() => { const d = document.querySelector('#diagnostics .diag.error');"
                          " return [d.dataset.line, d.dataset.column, d.textContent,"
                          " [...document.querySelectorAll('#gutter .err')].map(x => x.dataset.line)]; })()")
        assert diag[:2] == ["2", "1"] and "\n  ; getup\n  ^" in diag[2] and diag[3] == ["2"]
        assert b.evaluate("window.studio.snapshot") is None

        # Equivalence of two terms, as `dca equiv` decides it.
        b.evaluate("(() => { document.getElementById('eq-hide').value = 'start(*)';"
                   " document.getElementById('eq-go').click(); })()")
        b.wait_for("document.getElementById('eq-result').dataset.exit !== undefined")
        result = b.evaluate("[document.getElementById('eq-result').textContent,"
                            " document.getElementById('eq-result').dataset.exit]")
        assert result == ["equivalent (branching bisimulation)\n", "0"]

    width, height, distinct = _png_facts(shot)
    assert (width, height) == (WIDTH, HEIGHT)
    assert distinct > 50, "the screenshot looks blank"
    (tmp_path / "studio.png").write_bytes(shot)
    if os.environ.get("DCA_STUDIO_SHOT"):
        Path(os.environ["DCA_STUDIO_SHOT"]).write_bytes(shot)
