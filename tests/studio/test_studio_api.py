"""The studio's answers (:mod:`dcacli.studio.api`) and its HTTP server, without a browser:
each answer compared with the LTS the explorer gives for the same term."""

from __future__ import annotations

import json
import re
import urllib.error
import urllib.request
from importlib import resources
from pathlib import Path
from typing import Any

import pytest

from dcacli.studio.api import Studio, StudioError, is_spec_text
from dcacli.studio.server import ASSETS
from tests.course.exercises import run_command
from tests.studio.studio_helpers import follow, served, term_lts, world_events

REPO = Path(__file__).resolve().parents[2]


def test_a_session_follows_the_lts() -> None:
    term = "(ring :; snooze) # getup"
    lts = term_lts(term)
    studio = Studio()
    snap: Any = studio.load(term)["snapshot"]
    for choice in ("done(ring)", "done(snooze)", "done(ring)", "done(getup)"):
        assert snap["state"] == follow(lts, snap["trace"])
        labels = [e["label"] for e in snap["events"]]
        assert sorted(labels) == sorted(world_events(lts, snap["state"]))
        assert snap["svg"] is not None and f"<title>s{snap['state']}</title>" in snap["svg"]
        snap = studio.step(snap["session"], labels.index(choice) + 1)["snapshot"]
    assert snap["ended"] and snap["root_status"] == "ok" and snap["events"] == []
    assert [s["label"] for s in snap["reaction"]["steps"]][:2] == ["done(getup)", "stop(snooze)"]
    back = studio.undo(snap["session"])["snapshot"]
    assert back["depth"] == 3 and back["state"] == follow(lts, back["trace"])


def test_the_tree_shows_every_node_with_its_status() -> None:
    snap: Any = Studio().load("boil , grind")["snapshot"]
    tree = snap["tree"]
    assert tree["text"] == "main" and tree["status"] == "running"
    (par,) = tree["children"]
    assert par["text"] == "," and [c["text"] for c in par["children"]] == ["boil", "grind"]
    assert {c["status"] for c in par["children"]} == {"running"}


def test_diagnostics_are_located_and_no_session_starts() -> None:
    answer = Studio().load("boil , ; grind")
    assert answer["snapshot"] is None and not answer["ok"]
    (d,) = answer["diagnostics"]
    assert (d["severity"], d["line"], d["column"]) == ("error", 1, 8)


def test_a_spec_in_the_editor_is_a_spec(tmp_path: Path) -> None:
    text = (REPO / "docs/course/specs/pipeline.dca").read_text(encoding="utf-8")
    assert is_spec_text(text) and not is_spec_text("a , b")
    studio = Studio()
    answer: Any = studio.load(text, "pipeline.dca")
    assert answer["kind"] == "spec" and answer["diagnostics"] == []
    snap = studio.step(answer["snapshot"]["session"], 1)["snapshot"]
    assert snap["events"] == [] and not snap["ended"]
    assert "waiting for input" in snap["blocked"][0]["reason"]


def test_impossible_requests_are_answers_not_crashes() -> None:
    studio = Studio()
    snap: Any = studio.load("a")["snapshot"]
    assert "nothing to undo" in studio.undo(snap["session"])["error"]
    assert "no event 5" in studio.step(snap["session"], 5)["error"]
    with pytest.raises(StudioError, match="no session"):
        studio.step("nope", 1)
    blocked = studio.load("a<x")["snapshot"]["blocked"]
    assert blocked == [{"instance": "a", "reason": "waiting for input a.x, which no connection feeds"}]


def test_equivalence_is_the_commands() -> None:
    studio = Studio()
    no = studio.equiv("a , b", "b , a", ["--eq", "branching", "--view", "exact"])
    assert no["exit_code"] == 1 and "start(a)" in no["output"]
    yes = studio.equiv("a , b", "b , a", ["--hide", "start(*)"])
    assert yes == {"exit_code": 0, "equivalent": True, "output": "equivalent (branching bisimulation)\n"}
    bad = studio.equiv("a , b", "b , a", ["--eq", "nonsense"])
    assert bad["exit_code"] == 2


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=10) as r:
            return r.status, r.headers["Content-Type"], r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers["Content-Type"], e.read()


def _post(url: str, body: object) -> tuple[int, Any]:
    req = urllib.request.Request(url, json.dumps(body).encode(), {"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.load(r)
    except urllib.error.HTTPError as e:
        return e.code, json.load(e)


def test_the_server_serves_the_page_and_answers_json() -> None:
    with served("download # timer") as server:
        assert server.server_address[0] == "127.0.0.1"
        status, ctype, body = _get(server.url)
        assert status == 200 and ctype.startswith("text/html") and b"/static/studio.js" in body
        for name, kind in ASSETS.items():
            status, ctype, _ = _get(server.url + "static/" + name)
            assert (status, ctype) == (200, kind)
        assert _get(server.url + "static/../api.py")[0] == 404
        status, initial = _post(server.url + "api/load", {"text": "download # timer"})
        assert status == 200 and initial["snapshot"]["events"][1]["label"] == "done(timer)"
        assert _get(server.url + "api/initial")[2] == b'{"text": "download # timer", "file": "<editor>"}'
        assert _post(server.url + "api/step", {"session": "x"})[0] == 400
        assert _post(server.url + "api/nothing", {})[0] == 404


def test_the_page_fetches_nothing_from_elsewhere() -> None:
    for name in ASSETS:
        text = resources.files("dcacli.studio").joinpath("static", name).read_text(encoding="utf-8")
        assert not re.search(r"https?://|//cdn|@import", text), name


def test_the_command() -> None:
    got = run_command(("dca", "studio", "--help"))
    assert got.exit_code == 0 and "--port" in got.output
    got = run_command(("dca", "studio", "no/such/file.dca"))
    assert got.exit_code == 2 and "cannot read no/such/file.dca" in got.output
