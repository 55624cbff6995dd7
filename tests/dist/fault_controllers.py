"""Controllers of the fault tests: they start processes of their own and record their stop()."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from dcagen.runtime import Controller

#: what each started child runs: nothing, for a long time (the tests end it, or the guard)
CHILD = "import time; time.sleep(600)"


def _note(line: str) -> None:
    path = os.environ.get("DCA_TEST_STOP_FILE", "")
    if path:
        with open(path, "a") as fh:
            fh.write(line + "\n")


class Spawner(Controller):
    """Runs until stopped. When it starts it starts two processes, one in its own session,
    with ``DCA_TEST_MARKER`` and its path on their command lines, and leaves them running;
    it notes ``start``/``stop`` with the wall-clock time in ``DCA_TEST_STOP_FILE``. When
    ``DCA_TEST_HANG_STOP`` names it, its ``stop()`` never returns."""

    def run(self) -> None:
        marker = os.environ.get("DCA_TEST_MARKER", "")
        if marker:
            for own_session in (False, True):
                subprocess.Popen(
                    [sys.executable, "-c", CHILD, marker, self.path], start_new_session=own_session,
                    stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                )  # fmt: skip
        _note(f"start {self.path} {time.time()!r} {os.getpid()}")

    def stop(self) -> None:
        _note(f"stop {self.path} {time.time()!r} {os.getpid()}")
        if os.environ.get("DCA_TEST_HANG_STOP") == self.path:
            while True:
                time.sleep(1)


class Probe(Spawner):
    """A :class:`Spawner` that also writes what its process sees (working directory,
    ``sys.path``, environment names) as JSON to ``DCA_TEST_PROBE_FILE``-``<path>``."""

    def run(self) -> None:
        out = os.environ.get("DCA_TEST_PROBE_FILE", "")
        if out:
            seen = {"cwd": os.getcwd(), "sys_path": sys.path, "env": sorted(os.environ)}
            with open(f"{out}-{self.path}", "w") as fh:
                json.dump(seen, fh)
        super().run()
