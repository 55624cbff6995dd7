"""The playground's HTTP server: the page's assets and the :class:`~dcacli.studio.api.Studio`
answers, on 127.0.0.1 only.

``GET /`` and ``GET /static/NAME`` serve the files of ``dcacli/studio/static`` (package data,
read through :mod:`importlib.resources`; the page fetches nothing else); ``GET /api/initial``
the text the editor starts with (the spec given to ``dca studio``, or an example term);
``POST /api/load``, ``/api/step``, ``/api/undo``, ``/api/equiv`` take and give JSON (see
:mod:`dcacli.studio.api`). A request the studio cannot answer is a ``400`` with
``{"error": ...}``; anything else a ``404``. The server is single-threaded: one local page.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, HTTPServer
from importlib import resources
from typing import Any

from dcacli.studio.api import Studio, StudioError

__all__ = ["ASSETS", "StudioServer", "make_server"]

#: The page's files and their content types.
ASSETS = {
    "index.html": "text/html; charset=utf-8",
    "studio.js": "text/javascript; charset=utf-8",
    "studio.css": "text/css; charset=utf-8",
}

EXAMPLE = "(boil , grind) ; brew # timeout"


def asset(name: str) -> bytes:
    return resources.files("dcacli.studio").joinpath("static", name).read_bytes()


class StudioServer(HTTPServer):
    """An :class:`HTTPServer` that knows its studio and the editor's first text."""

    def __init__(self, address: tuple[str, int], studio: Studio, initial: dict[str, str]) -> None:
        super().__init__(address, _Handler)
        self.studio = studio
        self.initial = initial

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{host!s}:{port}/"


def _text(body: dict[str, Any], key: str) -> str:
    value = body.get(key)
    if not isinstance(value, str):
        raise StudioError(f"the request needs a text {key!r}")
    return value


def _routes(studio: Studio) -> dict[str, Callable[[dict[str, Any]], dict[str, Any]]]:
    def step(b: dict[str, Any]) -> dict[str, Any]:
        number = b.get("number")
        if not isinstance(number, int):
            raise StudioError("the request needs an event 'number'")
        return studio.step(_text(b, "session"), number)

    def equiv(b: dict[str, Any]) -> dict[str, Any]:
        options = b.get("options", [])
        if not isinstance(options, list) or not all(isinstance(o, str) for o in options):
            raise StudioError("'options' must be a list of strings")
        return studio.equiv(_text(b, "a"), _text(b, "b"), options)

    return {
        "/api/load": lambda b: studio.load(_text(b, "text"), b.get("file") or "<editor>"),
        "/api/step": step,
        "/api/undo": lambda b: studio.undo(_text(b, "session")),
        "/api/equiv": equiv,
    }


class _Handler(BaseHTTPRequestHandler):
    server: StudioServer

    def log_message(self, format: str, *args: Any) -> None:
        return  # quiet: the terminal shows only the URL

    def _send(self, status: HTTPStatus, body: bytes, ctype: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, status: HTTPStatus, obj: object) -> None:
        self._send(status, json.dumps(obj).encode("utf-8"), "application/json")

    def do_GET(self) -> None:
        path = self.path.split("?", 1)[0]
        name = "index.html" if path == "/" else path.removeprefix("/static/")
        if path == "/api/initial":
            self._json(HTTPStatus.OK, self.server.initial)
        elif (path == "/" or path.startswith("/static/")) and name in ASSETS:
            self._send(HTTPStatus.OK, asset(name), ASSETS[name])
        else:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such page {path}"})

    def do_POST(self) -> None:
        route = _routes(self.server.studio).get(self.path)
        if route is None:
            self._json(HTTPStatus.NOT_FOUND, {"error": f"no such request {self.path}"})
            return
        try:
            length = int(self.headers.get("Content-Length") or 0)
            body = json.loads(self.rfile.read(length) or b"{}")
            if not isinstance(body, dict):
                raise StudioError("the request must be a JSON object")
            self._json(HTTPStatus.OK, route(body))
        except (StudioError, ValueError) as e:
            self._json(HTTPStatus.BAD_REQUEST, {"error": str(e)})


def make_server(
    studio: Studio, initial: dict[str, str], port: int = 0, host: str = "127.0.0.1"
) -> StudioServer:
    """A server bound to ``host:port`` (``port`` 0: a free one, chosen by the system)."""
    return StudioServer((host, port), studio, initial)
