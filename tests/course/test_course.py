"""The course (``docs/course/``): every exercise's model answer, run through the real commands.

See :mod:`tests.course.exercises` for how an exercise is written. Each model answer is one
test: its commands must exit as stated and print the lines it shows.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.course.exercises import COURSE, Command, Exercise, Outcome, exercises, lessons, mismatch, run

ALL: list[Exercise] = [ex for path in lessons() for ex in exercises(path)]


def test_the_course_has_eight_to_ten_lessons_each_with_exercises() -> None:
    paths = lessons()
    assert 8 <= len(paths) <= 10, [p.name for p in paths]
    for path in paths:
        mine = [ex for ex in ALL if ex.lesson == path.name]
        assert len(mine) >= 3, f"{path.name} has {len(mine)} exercises"
        number = int(path.name[:2])
        assert all(ex.number.startswith(f"{number}.") for ex in mine), path.name


def test_the_index_links_every_lesson_and_the_cheatsheet() -> None:
    index = (COURSE / "README.md").read_text(encoding="utf-8")
    for path in [*lessons(), COURSE / "cheatsheet.md"]:
        assert f"({path.name})" in index, path.name


def test_specs_the_lessons_name_exist() -> None:
    for ex in ALL:
        for cmd in ex.commands:
            for arg in cmd.argv:
                if arg.endswith(".dca"):
                    assert (COURSE.parents[1] / arg).is_file(), (ex.id, arg)


@pytest.mark.parametrize("ex", ALL, ids=[ex.id for ex in ALL])
def test_model_answer(ex: Exercise) -> None:
    problems = run(ex)
    assert not problems, "\n".join(problems)


def test_a_wrong_answer_is_caught() -> None:
    cmd = Command(("dca", "equiv", "a , b", "b , a"), ("equivalent (branching bisimulation)",), 0, 1)
    got = Outcome(1, "not equivalent (branching bisimulation)\n")
    assert mismatch(cmd, got) == "exit code 1, expected 0"
    assert mismatch(cmd, Outcome(0, "no\n")) is not None
    # Expected lines are matched in order.
    two = Command(("dca",), ("second", "first"), 0, 1)
    assert mismatch(two, Outcome(0, "first\nsecond\n")) is not None
    assert mismatch(two, Outcome(0, "second\nfirst\n")) is None


def test_a_block_without_its_question_is_an_error(tmp_path: Path) -> None:
    lesson = tmp_path / "01-x.md"
    lesson.write_text("Some text.\n\n```dca-exercise\n$ dca show a\n```\n", encoding="utf-8")
    with pytest.raises(ValueError, match="without an \\*\\*Exercise"):
        list(exercises(lesson))
    lesson.write_text("**Exercise 1.1** A question.\n\nNo answer.\n", encoding="utf-8")
    with pytest.raises(ValueError, match="has no dca-exercise block"):
        list(exercises(lesson))
