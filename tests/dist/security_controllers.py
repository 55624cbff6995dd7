"""Controllers of the attack tests (tests/dist/secure.dca)."""

from __future__ import annotations

from dcagen.runtime import Controller, Input, Output

#: what only a forged sample carries: the detector fires on it
FORGED = 1000


class Slow(Controller):
    """Ends ``done`` 2.5 s after it starts: the window in which the attacks run."""

    period = 2.5

    def calc(self) -> None:
        self.done(True)


class Source(Controller):
    """Writes 1, 2, 3, ... every 20 ms."""

    Out = Output()
    period = 0.02

    def run(self) -> None:
        self.k = 0

    def calc(self) -> None:
        self.k += 1
        self.Out.write(self.k)


class Detector(Controller):
    """Fires (``done``) on a value of at least :data:`FORGED`."""

    In = Input()
    period = 0.02

    def calc(self) -> None:
        if self.In.read(default=0) >= FORGED:
            self.done(True)
