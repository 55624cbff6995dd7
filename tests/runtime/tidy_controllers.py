"""Scripted controllers for the paper's tidy-up task (``examples/tidy_up.dca``), in simulated time.

``Timeout(host, seconds)`` ends after ``seconds``. ``FindObject(host, object)`` searches
for a random time and ends ``done`` (found) or ``fail`` (not found); ``PlaceObject``
takes ``PLACE_TIME``. The random draws come from ``SCRIPT`` (set by a test) or from a
generator seeded by ``SEED``; calc runs every 0.1 s, as a real search loop would.
"""

from __future__ import annotations

import random

from dcagen.runtime import Controller

PLACE_TIME = 5.0
SEED = 1
#: object -> (search time, found?); objects not in it are drawn from the seeded generator
SCRIPT: dict[str, tuple[float, bool]] = {}
_rng = random.Random(SEED)
CALCS: list[tuple[str, float]] = []


class Timeout(Controller):
    """Ends after its ``seconds`` argument."""

    period = 0.1

    def run(self) -> None:
        self.deadline = self.now() + float(self.params["seconds"])

    def calc(self) -> None:
        if self.now() >= self.deadline - 1e-9:
            self.done("timeout")


class FindObject(Controller):
    period = 0.1

    def run(self) -> None:
        obj = self.params["object"]
        t, found = SCRIPT.get(obj) or (_rng.uniform(5.0, 60.0), _rng.random() < 0.8)
        self.until, self.found = self.now() + t, found

    def calc(self) -> None:
        CALCS.append((self.path, self.now()))
        if self.now() >= self.until - 1e-9:
            if self.found:
                self.done(self.params["object"])
            else:
                self.fail(f"{self.params['object']} not found")


class PlaceObject(Controller):
    period = 0.1

    def run(self) -> None:
        self.until = self.now() + PLACE_TIME

    def calc(self) -> None:
        CALCS.append((self.path, self.now()))
        if self.now() >= self.until - 1e-9:
            self.done(self.params["object"])
