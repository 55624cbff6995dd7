"""``dca sim`` driven as a user drives it: in a pseudo-terminal, typing choices and reading
the screen; and its scripted mode, whose transcript is the same."""

from __future__ import annotations

import os
import select
import subprocess
import sys
import time
from pathlib import Path

from tests.teach.teach_helpers import dca

ROOT = Path(__file__).resolve().parents[2]


class Terminal:
    """A ``dca`` process on a pseudo-terminal: ``expect`` reads until a text appears."""

    def __init__(self, *argv: str) -> None:
        self.master, slave = os.openpty()
        env = {**os.environ, "PYTHONUNBUFFERED": "1", "NO_COLOR": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "dcacli", *argv],
            stdin=slave,
            stdout=slave,
            stderr=slave,
            cwd=ROOT,
            env=env,
        )
        os.close(slave)
        self.screen = ""

    def expect(self, text: str, timeout: float = 30.0) -> str:
        deadline = time.monotonic() + timeout
        while text not in self.screen:
            left = deadline - time.monotonic()
            assert left > 0, f"{text!r} never appeared; the screen:\n{self.screen}"
            ready, _, _ = select.select([self.master], [], [], left)
            if ready:
                try:
                    chunk = os.read(self.master, 65536).decode("utf-8", "replace")
                except OSError:  # the process has gone: its pty reports EIO
                    chunk = ""
                if not chunk:
                    assert text in self.screen, f"{text!r} never appeared; the screen:\n{self.screen}"
                self.screen += chunk.replace("\r\n", "\n")
        return self.screen

    def type(self, line: str) -> None:
        self.screen = ""
        os.write(self.master, (line + "\n").encode())

    def close(self) -> int:
        try:
            return self.proc.wait(timeout=30)
        finally:
            os.close(self.master)


def test_a_user_picks_events_by_number_undoes_and_quits() -> None:
    t = Terminal("sim", "a , b ; c # d")
    try:
        screen = t.expect("> ")
        assert "1  done(a)" in screen and "2  done(b)" in screen
        assert "├── a  [running]" in screen
        t.type("2")
        screen = t.expect("> ")
        assert (
            "start(c)" in screen
            and "`;` (1:7): its left side has ended ✓, so its right side starts" in screen
        )
        assert "c  [running]" in screen
        t.type("done(c)")
        screen = t.expect("> ")
        assert "stop(d)" in screen and "its right side is stopped" in screen
        t.type("u")
        screen = t.expect("> ")
        assert "undone" in screen and "3  done(d)" in screen
        t.type("9")
        assert "no event 9" in t.expect("> ")
        t.type("q")
        assert t.close() == 0
    finally:
        if t.proc.poll() is None:
            t.proc.kill()


def test_the_script_prints_the_transcript_a_user_sees(tmp_path: Path) -> None:
    code, out, _ = dca("sim", "a? # b!", "--script", "fail(b)")
    assert code == 0
    assert "> fail(b)" in out and "stop(a)" in out and "its right side ended ✗ first" in out
    assert "the run has ended (fail(main))" in out
    script = tmp_path / "ex.txt"
    script.write_text("# an exercise\n1\nu\n2\n", encoding="utf-8")
    code, out2, _ = dca("sim", "a? # b!", "--script", str(script), "--no-tree")
    assert code == 0 and out2.count("> ") == 3 and "[running]" not in out2
    code, _, err = dca("sim", "a ; b", "--script", "done(b)")
    assert code == 2 and "script choice 1" in err and "possible: done(a)" in err


def test_sim_draws_the_current_state(tmp_path: Path) -> None:
    import shutil

    if shutil.which("dot") is None:
        code, _, err = dca("sim", "a ; b", "--script", "1", "--svg", str(tmp_path / "s{n}.svg"))
        assert code == 2 and "dot" in err.lower()
        return
    code, _, _ = dca("sim", "a ; b", "--script", "1", "--svg", str(tmp_path / "s{n}.svg"))
    assert code == 0
    pictures = sorted(p.name for p in tmp_path.iterdir())
    assert pictures == ["s0.svg", "s1.svg"]
    assert "#ffe680" in (tmp_path / "s1.svg").read_text(encoding="utf-8")  # the highlight's fill
