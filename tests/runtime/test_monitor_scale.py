"""``dca run --monitor`` on specs whose flat LTS the gate never builds: the tidy-up task
with 1,000 objects and a fleet of 100 door systems, decided by the compositional engine,
run with stand-in controllers and monitored by stepping the semantics
(:class:`dcagen.monitor_step.StepMonitor`); a stand-in that does what the spec does not
allow is stopped there (exit 4)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from benchmarks.bench_explore import tidy_up_spec
from benchmarks.bench_scale import DOOR, fleet_spec, robots_spec
from dcacli.main import dca_main
from dcagen.runtime import read_jsonl
from semantics.frontend import load_file

#: A module of stand-ins: one class per controller type, calling ``done`` a few periods after
#: it starts when its type may end by itself and needs no input (``SLOW`` types: a hundred
#: periods); ``ROGUE`` names an instance that ends although its type runs for ever.
STANDINS = """
import zlib
from dcagen.runtime import Controller

ROGUE = {rogue!r}
SLOW = {{"Timeout"}}

def make(name, inputs, outputs, ends):
    def run(self):
        self.left = 100 if name in SLOW else 1 + zlib.crc32(self.path.encode()) % 7
    def calc(self):
        self.left -= 1
        if self.left <= 0 and (ends or self.path == ROGUE):
            self.done()
    ns = {{"EXTRA_INPUTS": inputs, "EXTRA_OUTPUTS": outputs, "period": 1.0, "run": run, "calc": calc}}
    return type(name, (Controller,), ns)

CONTROLLERS = {{
{classes}
}}
"""


def _standins(spec: Path, out: Path, rogue: str = "") -> Path:
    res = load_file(str(spec))
    assert res.model is not None
    rows = [
        f"    {t.name!r}: make({t.name!r}, {t.inputs!r}, {t.outputs!r}, {t.can_terminate and not t.needs}),"
        for t in res.model.controller_types.values()
    ]
    out.write_text(STANDINS.format(rogue=rogue, classes="\n".join(rows)), encoding="utf-8")
    return out


def _fleet(tmp_path: Path, k: int) -> Path:
    for f in DOOR.glob("*.dca"):
        shutil.copy(f, tmp_path / f.name)
    spec = tmp_path / "fleet.dca"
    spec.write_text(fleet_spec(k), encoding="utf-8")
    return spec


@pytest.mark.timeout(240)
def test_the_tidy_up_task_with_1000_objects_runs_monitored(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = tmp_path / "tidy.dca"
    spec.write_text(tidy_up_spec(1000), encoding="utf-8")
    ctrls = _standins(spec, tmp_path / "standins.py")
    trace = tmp_path / "trace.jsonl"
    argv = ["run", str(spec), "--controllers", str(ctrls), "--monitor", "--quiet", "--trace", str(trace)]
    code = dca_main([*argv, "--accept", "resource-conflict:arm: 1,000 controllers"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert err.strip().endswith("main: done")
    events = read_jsonl(trace.open())
    assert sum(e.label.startswith("done(main.place") for e in events) == 1000
    assert [e.label for e in events[-2:]] == ["stop(main.timeout)", "done(main)"]


@pytest.mark.timeout(240)
def test_five_robots_with_forty_branches_in_a_middle_phase_run_monitored(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``robot1 , … , robot5``, each ``init ; (find1 : place1 , … , find40 : place40) ;
    cleanup``: the gate decides it by following each robot down phase by phase, and the run
    goes through every phase of every robot under the monitor."""
    spec = tmp_path / "phases.dca"
    spec.write_text(robots_spec(5, 40, phases=True), encoding="utf-8")
    ctrls = _standins(spec, tmp_path / "standins.py")
    trace = tmp_path / "trace.jsonl"
    accept = [f"--accept=resource-conflict:arm{j}: 40 controllers" for j in range(1, 6)]
    argv = ["run", str(spec), "--controllers", str(ctrls), "--monitor", "--quiet", "--trace", str(trace)]
    code = dca_main([*argv, *accept])
    err = capsys.readouterr().err
    assert code == 0, err
    events = [e.label for e in read_jsonl(trace.open())]
    for j in range(1, 6):
        robot = f"main.robot{j}"
        assert sum(e.startswith(f"done({robot}.place") for e in events) == 40
        # its branches start after its `init` has ended, its `cleanup` after them
        assert events.index(f"done({robot}.init)") < events.index(f"start({robot}.find1)")
        last = max(i for i, e in enumerate(events) if e.startswith(f"done({robot}.place"))
        assert last < events.index(f"start({robot}.cleanup)")
    assert events[-1] == "done(main)"


@pytest.mark.timeout(240)
def test_a_fleet_of_100_door_systems_is_monitored_and_a_rogue_controller_stopped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _fleet(tmp_path, 100)
    accept = [
        "--accept=resource-conflict:base: 100 controllers",
        "--accept=resource-conflict:arm: 100 controllers",
        "--accept=resource-conflict:gripper: 200 controllers",
    ]
    argv = ["run", str(spec), "--monitor", "--quiet", "--until", "20", *accept]
    ok = _standins(spec, tmp_path / "standins.py")
    assert dca_main([*argv, "--controllers", str(ok)]) == 5  # every robot runs for ever
    assert "did not end" in capsys.readouterr().err
    # the force limit runs for ever (ForceLimit declares it): ending it is not allowed
    bad = _standins(spec, tmp_path / "rogue.py", rogue="main.robot57.forcelimit.limit")
    assert dca_main([*argv, "--controllers", str(bad)]) == 4
    err = capsys.readouterr().err
    assert "done(main.robot57.forcelimit.limit)" in err and "is not allowed by the verified LTS" in err
    # the monitor stepped the semantics: there is no LTS state to name
    assert "the configuration after" in err and "LTS state" not in err
