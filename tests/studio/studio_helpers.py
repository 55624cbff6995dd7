"""What the studio tests share: a served studio, and the LTS of a term read independently of
the studio (the front end and the explorer, no session) to compare the page against."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from dcacli.studio.api import Studio
from dcacli.studio.server import StudioServer, make_server
from semantics.explore import explore
from semantics.inline import load_inline
from semantics.lts import Lts


@contextmanager
def served(initial: str = "a , b") -> Iterator[StudioServer]:
    server = make_server(Studio(), {"text": initial, "file": "<editor>"}, 0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()
        thread.join(10)


def term_lts(term: str) -> Lts:
    result = load_inline(term)
    assert result.model is not None, [d.message for d in result.diagnostics]
    return explore(result.model, max_states=10_000)


def full(label: str, root: str = "main") -> str:
    """``done(a)`` -> ``done(main.a)``; ``start(main)`` stays."""
    kind, _, rest = label.partition("(")
    path = rest[:-1]
    return f"{kind}({root if path == 'main' else root + '.' + path})"


def follow(lts: Lts, labels: list[str]) -> int:
    """The state the run ``labels`` (relative, as the page shows them) leads to."""
    cur = lts.initial
    for label in labels:
        nxt = [lts.transitions[t].dst for t in lts.out[cur] if str(lts.transitions[t].label) == full(label)]
        assert len(nxt) == 1, (cur, label, nxt)
        cur = nxt[0]
    return cur


def world_events(lts: Lts, state: int) -> list[str]:
    """The controller events the LTS offers in ``state``, as the page labels them."""
    out = []
    for t in lts.out[state]:
        tr = lts.transitions[t]
        if tr.world:
            kind, _, rest = str(tr.label).partition("(")
            out.append(f"{kind}({rest[:-1].removeprefix('main.')})")
    return out
