"""Robots on separate network namespaces: a partition, writes on both sides, the heal, a late joiner.

Each robot runs ``dca config replicate`` on its own database; the writes are made in the
database file, as ``dca config set`` on that robot makes them."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from dcagen.config import ConfigStore
from tests.config.netns import Team, unavailable

WHY = unavailable()
pytestmark = [pytest.mark.slow, pytest.mark.skipif(bool(WHY), reason=WHY or "ok")]


@pytest.fixture
def team(tmp_path: Path) -> Iterator[Team]:
    t = Team(tmp_path, 3)
    try:
        yield t
    finally:
        t.close()


@pytest.mark.timeout(90)
def test_a_partition_heals_with_every_write_kept_and_a_late_joiner_catches_up(team: Team) -> None:
    team.start("robot1", [])
    team.start("robot2", ["robot1"])
    team.write("robot1", {"door.force_limit": 60.0}, "setup")
    team.converged(["robot1", "robot2"], within=15)

    team.cut("robot2")
    # each side keeps working: its own keys, and the same key written on both sides
    team.write("robot1", {"door.force_limit": 55.0, **{f"robot1.j{i}": i for i in range(50)}}, "alice")
    team.write("robot2", {"door.force_limit": 65.0, **{f"robot2.j{i}": i for i in range(50)}}, "bob")
    team.write("robot2", {"door.force_limit": 66.0}, "bob")
    time.sleep(1.0)
    with ConfigStore.open(team.db("robot1")) as s:
        assert s.lookup("robot2.j0") is None, "the partition let a write through"

    team.heal("robot2")
    team.converged(["robot1", "robot2"], within=30)
    entries, history = team.view("robot1")
    keys = {k for k, _, _ in entries}
    assert {f"robot1.j{i}" for i in range(50)} | {f"robot2.j{i}" for i in range(50)} <= keys
    with ConfigStore.open(team.db("robot2")) as s:
        writes = s.history("door.force_limit")
        assert sorted(r.value() for r in writes) == [55.0, 60.0, 65.0, 66.0]  # nothing lost
        assert s.get("door.force_limit").order == max(r.order for r in writes)  # the rule

    team.start("robot3", ["robot1"])
    team.converged(["robot1", "robot2", "robot3"], within=15)
    assert team.view("robot3") == (entries, history)


def _log_length(team: Team, robot: str) -> int:
    from dcagen.config.replica import ReplicaLog

    with ConfigStore.open(team.db(robot)) as s:
        return len(ReplicaLog(s).log)


@pytest.mark.timeout(150)
def test_the_log_is_compacted_and_a_partition_and_a_late_joiner_still_lose_nothing(team: Team) -> None:
    from dcagen.config.replica import COMPACT_AT

    team.start("robot1", [])
    team.start("robot2", ["robot1"])
    for i in range(COMPACT_AT + 10):
        team.write("robot1" if i % 2 else "robot2", {"door.speed": float(i), f"k.n{i % 7}": i}, "setup")
    team.converged(["robot1", "robot2"], within=30)
    deadline = time.monotonic() + 30
    while _log_length(team, "robot1") >= COMPACT_AT:  # both acknowledged: the leader folded
        assert time.monotonic() < deadline, "the log was never compacted"
        time.sleep(0.2)

    team.cut("robot2")
    for i in range(COMPACT_AT + 10):
        team.write("robot1", {"door.speed": -float(i), f"robot1.j{i}": i}, "alice")
    team.write("robot2", {"door.speed": 99.0, "robot2.j": 1}, "bob")
    time.sleep(1.5)  # robot1 compacts only what robot2 had acknowledged before the cut
    team.heal("robot2")
    team.converged(["robot1", "robot2"], within=30)
    entries, history = team.view("robot1")
    assert len(history) == 2 * (COMPACT_AT + 10) + 2 * (COMPACT_AT + 10) + 2  # every write, on both
    team.start("robot3", ["robot1"])
    deadline = time.monotonic() + 30
    while team.view("robot3")[0] != entries:  # the snapshot and the tail: every current value
        assert time.monotonic() < deadline, "the late joiner did not catch up"
        time.sleep(0.2)
