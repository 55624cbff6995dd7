"""Controllers of the distributed-run tests (wall-clock or simulated time alike)."""

from __future__ import annotations

import os
import time

from dcagen.runtime import Controller, Input, Output


class Timer(Controller):
    """Ends ``done`` one period after it starts."""

    period = 0.05

    def calc(self) -> None:
        self.done(self.path)


class Forever(Controller):
    """Runs until it is stopped."""


class Source(Controller):
    """Writes 1, 2, 3, ... every 10 ms."""

    Out = Output()
    period = 0.01

    def run(self) -> None:
        self.k = 0

    def calc(self) -> None:
        self.k += 1
        self.Out.write(self.k)


class Sink(Controller):
    """Ends ``done`` once a pushed value reaches 5."""

    In = Input()
    period = 0.01

    def calc(self) -> None:
        v = self.In.read(default=0)
        if v >= 5:
            self.done(v >= 5)


class PullSink(Controller):
    """Ends ``done`` once the pulled value reaches 3."""

    In = Input(pull=True)
    period = 0.01

    def calc(self) -> None:
        v = self.In.read(default=0)
        if v >= 3:
            self.done(True)


class Crasher(Controller):
    """Runs forever; when ``DCA_TEST_CRASH`` names it, it kills its own process 0.3 s after
    it started, writing the wall-clock time of the crash to ``DCA_TEST_CRASH_FILE`` first."""

    period = 0.05

    def run(self) -> None:
        self.t0 = time.time()

    def calc(self) -> None:
        if os.environ.get("DCA_TEST_CRASH") == self.path and time.time() - self.t0 > 0.3:
            with open(os.environ["DCA_TEST_CRASH_FILE"], "w") as fh:
                fh.write(repr(time.time()))
            os._exit(9)
