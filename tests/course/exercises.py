"""The course's exercises (``docs/course/*.md``), read from the lessons and run for real.

An exercise is a paragraph that begins ``**Exercise N.M**`` (the question, for the
student) followed by its model answer: a fenced block tagged ``dca-exercise`` holding a
transcript, as a terminal shows it::

    $ dca equiv "a , b" "b , a" --hide 'start(*)'
    equivalent (branching bisimulation)
    # exit 0

Each ``$`` line is a command (``dca ...`` or ``dca-check ...``, split as a POSIX shell
would, run from the repository root); the lines after it are what its output (stdout and
stderr together) must contain, each as a substring of one output line, in this order
(other lines may come between); ``# exit N`` is the exit code it must end with (default 0).
A line ``# ...`` other than ``# exit`` is a comment. :func:`run` runs the commands in this
process through the same entry points as the console scripts (:mod:`dcacli.main`).

``python -m tests.course.exercises [LESSON.md ...]`` prints every command's real output,
for writing a lesson.
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from dcacli.main import check_main, dca_main

__all__ = ["COURSE", "Command", "Exercise", "Outcome", "exercises", "lessons", "run", "run_command"]

COURSE = Path(__file__).resolve().parents[2] / "docs" / "course"
REPO = COURSE.parents[1]

_TAG = "dca-exercise"
_FENCE = re.compile(rf"^```{_TAG}\s*$")
_QUESTION = re.compile(r"^\*\*Exercise (\d+\.\d+)\*\*")


@dataclass(frozen=True)
class Command:
    """One ``$`` line of a model answer and what its output must show."""

    argv: tuple[str, ...]
    expected: tuple[str, ...]
    exit_code: int
    line: int


@dataclass(frozen=True)
class Exercise:
    """An exercise: where it is, its number, its question, its model answer."""

    lesson: str
    number: str
    question: str
    commands: tuple[Command, ...]
    line: int

    @property
    def id(self) -> str:
        return f"{self.lesson}:{self.number}"


@dataclass(frozen=True)
class Outcome:
    exit_code: int
    output: str


def lessons() -> list[Path]:
    """The lesson files, in course order (``NN-*.md``)."""
    return sorted(COURSE.glob("[0-9][0-9]-*.md"))


def _commands(body: list[tuple[int, str]], where: str) -> tuple[Command, ...]:
    cmds: list[Command] = []
    argv: list[str] | None = None
    expected: list[str] = []
    code, start = 0, 0

    def flush() -> None:
        if argv is not None:
            cmds.append(Command(tuple(argv), tuple(expected), code, start))

    for n, text in body:
        if text.startswith("$ "):
            flush()
            argv, expected, code, start = shlex.split(text[2:]), [], 0, n
        elif argv is None:
            if text.strip():
                raise ValueError(f"{where}:{n}: a dca-exercise block must begin with a `$ command` line")
        elif m := re.fullmatch(r"# exit (\d+)", text.strip()):
            code = int(m.group(1))
        elif text.startswith("#") or not text.strip():
            continue
        else:
            expected.append(text.strip())
    flush()
    if not cmds:
        raise ValueError(f"{where}: a dca-exercise block without a command")
    return tuple(cmds)


def exercises(path: Path) -> Iterator[Exercise]:
    """The exercises of one lesson, in order; a block without its question (or a question
    without its block) is a :class:`ValueError` naming the line."""
    lines = path.read_text(encoding="utf-8").splitlines()
    question: tuple[str, str, int] | None = None
    i = 0
    while i < len(lines):
        text = lines[i]
        if m := _QUESTION.match(text):
            if question is not None:
                raise ValueError(f"{path.name}:{question[2]}: exercise {question[0]} has no {_TAG} block")
            para = [text]
            while i + 1 < len(lines) and lines[i + 1].strip():
                i += 1
                para.append(lines[i])
            question = (m.group(1), " ".join(p.strip() for p in para), i + 1)
        elif _FENCE.match(text):
            if question is None:
                raise ValueError(f"{path.name}:{i + 1}: a {_TAG} block without an **Exercise N.M** question")
            body: list[tuple[int, str]] = []
            i += 1
            while i < len(lines) and lines[i].strip() != "```":
                body.append((i + 1, lines[i]))
                i += 1
            number, q, at = question
            yield Exercise(path.name, number, q, _commands(body, path.name), at)
            question = None
        i += 1
    if question is not None:
        raise ValueError(f"{path.name}:{question[2]}: exercise {question[0]} has no dca-exercise block")


def run_command(argv: tuple[str, ...]) -> Outcome:
    """Run ``dca ...`` or ``dca-check ...`` here, from the repository root."""
    entry = {"dca": dca_main, "dca-check": check_main}.get(argv[0])
    if entry is None:
        raise ValueError(f"a model answer runs dca or dca-check, not {argv[0]!r}")
    buf = io.StringIO()
    with contextlib.chdir(REPO), contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        try:
            code = entry(list(argv[1:]))
        except SystemExit as e:  # argparse's usage errors
            code = e.code if isinstance(e.code, int) else 2
    return Outcome(code, buf.getvalue())


def mismatch(cmd: Command, got: Outcome) -> str | None:
    """Why ``got`` is not what ``cmd`` expects, or ``None``."""
    if got.exit_code != cmd.exit_code:
        return f"exit code {got.exit_code}, expected {cmd.exit_code}"
    out = [line.rstrip() for line in got.output.splitlines()]
    at = 0
    for want in cmd.expected:
        while at < len(out) and want not in out[at]:
            at += 1
        if at == len(out):
            return f"no line containing {want!r} (in order)"
        at += 1
    return None


def run(ex: Exercise) -> list[str]:
    """Every way the model answer of ``ex`` fails (none: it is right)."""
    problems = []
    for cmd in ex.commands:
        got = run_command(cmd.argv)
        why = mismatch(cmd, got)
        if why is not None:
            shown = shlex.join(cmd.argv)
            problems.append(f"{ex.lesson}:{cmd.line}: $ {shown}\n  {why}\n  output:\n{got.output}")
    return problems


def main(argv: list[str]) -> int:
    paths = [Path(a) for a in argv] or lessons()
    for path in paths:
        for ex in exercises(path):
            print(f"== {ex.id} {ex.question[:70]}")
            for cmd in ex.commands:
                got = run_command(cmd.argv)
                print(f"$ {shlex.join(cmd.argv)}   [exit {got.exit_code}]")
                print(got.output.rstrip())
                why = mismatch(cmd, got)
                print(f"-- {'OK' if why is None else 'MISMATCH: ' + why}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
