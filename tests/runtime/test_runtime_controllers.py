"""The controller base class and the supervisor tree's life cycle.

Two-phase start (every init() before any run()), hook exceptions becoming fail(x) with
the reason kept, periodic calc from the clock, done/fail ignored once ended or stopped,
data flowing controller to controller only while the connection set is active (also
across groups through external_io), push and pull inputs.
"""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from dcagen.runtime import (
    Controller,
    DeploymentError,
    EmbeddedTransport,
    Input,
    Output,
    RunStatus,
    Runtime,
    SimClock,
)
from tests.runtime.runtime_helpers import deployment_of_text

LOG: list[str] = []
ONE = (
    'controller A(h) { }\nprocess main() { instantiated_processes { a instof A("h"); } '
    "internal_event_actions { a } }"
)


class Logging(Controller):
    def init(self) -> None:
        LOG.append(f"init {self.path}")

    def run(self) -> None:
        LOG.append(f"run {self.path}")


class EndsAfter(Logging):
    delay = 1.0

    def run(self) -> None:
        super().run()
        self._dca.transport.call_later(self.delay, lambda: self.done(self.path))


TWO = """
controller A(h) { }
controller B(h) { }
process G() { instantiated_processes { b instof B("h"); } internal_event_actions { b } }
process main() { instantiated_processes { a instof A("h"); g instof G(); } internal_event_actions { a ; g } }
"""


def test_every_init_runs_before_the_run_signal() -> None:
    LOG.clear()
    _, dep = deployment_of_text(TWO)
    res = Runtime(dep, {"A": EndsAfter, "B": EndsAfter}).run()
    assert res.status is RunStatus.DONE
    inits = [i for i, x in enumerate(LOG) if x.startswith("init")]
    runs = [i for i, x in enumerate(LOG) if x.startswith("run")]
    assert len(inits) == 2 and max(inits) < min(runs)
    assert res.trace[0].label == "start(main)"
    assert [(e.label, e.time) for e in res.trace if e.kind.value == "done"] == [
        ("done(main.a)", 1.0),
        ("done(main.g.b)", 2.0),
        ("done(main.g)", 2.0),
        ("done(main)", 2.0),
    ]


class BadInit(Controller):
    def init(self) -> None:
        raise RuntimeError("no hardware")


def test_an_init_failure_means_no_run_signal() -> None:
    _, dep = deployment_of_text(TWO)
    res = Runtime(dep, {"A": EndsAfter, "B": BadInit}).run()
    assert res.status is RunStatus.INIT_FAILED
    assert "main.g.b" in res.reason and "RuntimeError: no hardware" in res.reason
    assert res.trace == ()


class RaisesInRun(Controller):
    def run(self) -> None:
        raise ValueError("bad gain 'k'")


class RaisesInCalc(Controller):
    period = 0.5

    def calc(self) -> None:
        if self.now() >= 1.0:
            raise ZeroDivisionError("division by zero")


@pytest.mark.parametrize(
    ("cls", "reason", "t"),
    [
        (RaisesInRun, "ValueError: bad gain 'k'", 0.0),
        (RaisesInCalc, "ZeroDivisionError: division by zero", 1.0),
    ],
)
def test_exceptions_in_hooks_become_fail_with_the_reason(
    cls: type[Controller], reason: str, t: float
) -> None:
    _, dep = deployment_of_text(TWO.replace("controller A(h) { }", "controller A(h) { may fail; }"))
    res = Runtime(dep, {"A": cls, "B": EndsAfter}).run()
    fails = [e for e in res.trace if e.label == "fail(main.a)"]
    assert len(fails) == 1 and fails[0].reason == reason and fails[0].time == t
    # `;` goes on after the failure: b still runs, and main ends as g does.
    assert res.status is RunStatus.DONE


class Periodic(Controller):
    period = 0.25
    calls: ClassVar[list[tuple[str, float]]] = []

    def calc(self) -> None:
        Periodic.calls.append((self.path, self.now()))
        if self.now() >= 1.0:
            self.done(1)
            self.done(2)  # ignored: already ended
            self.fail("late")  # ignored too


def test_periodic_calc_and_ending_once() -> None:
    Periodic.calls = []
    text = ONE.replace("{ }", "{ may fail; }", 1)
    _, dep = deployment_of_text(text)
    res = Runtime(dep, {"A": Periodic}).run()
    assert [t for _, t in Periodic.calls] == [0.25, 0.5, 0.75, 1.0]
    assert [e.label for e in res.trace] == ["start(main)", "start(main.a)", "done(main.a)", "done(main)"]
    assert res.trace[2].value == "1"


class StopRaises(Controller):
    def stop(self) -> None:
        raise OSError("motor driver gone")


def test_an_exception_in_stop_is_kept_as_a_note() -> None:
    text = (
        "controller A(h) { }\ncontroller B(h) { }\n"
        'process main() { instantiated_processes { a instof A("h"); b instof B("h"); } '
        "internal_event_actions { a # b } }"
    )
    _, dep = deployment_of_text(text)
    res = Runtime(dep, {"A": StopRaises, "B": EndsAfter}).run()
    stop = next(e for e in res.trace if e.label == "stop(main.a)")
    assert "OSError: motor driver gone" in stop.note
    assert res.status is RunStatus.DONE


FLOW = """
controller Source(h) { outputs Out; runs forever; }
controller Sink(h) { inputs In, Pulled; }
process Feeder() {
  instantiated_processes { s instof Source("h"); }
  external_io { Out = s, Out; }
  internal_event_actions { s }
}
process main() {
  instantiated_processes { f instof Feeder(); k instof Sink("h"); }
  internal_connections(f, l1) { f, Out -> k, In; f, Out -> k, Pulled; }
  internal_event_actions { f[l1] # k }
}
"""


class Source(Controller):
    Out = Output()
    period = 1.0

    def calc(self) -> None:
        self.Out.write(self.now())


class Sink(Controller):
    In = Input()
    Pulled = Input(pull=True)
    period = 1.0
    seen: ClassVar[list[tuple[float, Any, Any, bool]]] = []

    def calc(self) -> None:
        Sink.seen.append((self.now(), self.In.read(), self.Pulled.read(), self.In.fed))
        if self.now() >= 3.0:
            self.done()


def test_data_flows_between_groups_only_while_the_set_is_active() -> None:
    Sink.seen = []
    _, dep = deployment_of_text(FLOW)
    transport = EmbeddedTransport(SimClock())
    rt = Runtime(dep, {"Source": Source, "Sink": Sink}, transport=transport)
    res = rt.run()
    assert res.status is RunStatus.DONE
    # Source calc runs before Sink calc at each tick (scheduled first): Sink sees this tick's value.
    assert [(t, a, b) for t, a, b, _ in Sink.seen] == [(1.0, 1.0, 1.0), (2.0, 2.0, 2.0), (3.0, 3.0, 3.0)]
    assert all(fed for *_, fed in Sink.seen)
    assert transport.data_messages == 3  # pushed to `In` only; `Pulled` reads on demand
    assert transport.active_sets() == frozenset()  # f was stopped: its set is inactive again


def test_missing_classes_and_ports_are_named() -> None:
    _, dep = deployment_of_text(FLOW)
    with pytest.raises(DeploymentError, match="Sink"):
        Runtime(dep, {"Source": Source})

    class NoPorts(Controller):
        pass

    with pytest.raises(DeploymentError, match="lacks input port 'In'"):
        Runtime(dep, {"Source": Source, "Sink": NoPorts})


def test_timeout_and_stall_statuses() -> None:
    text = ONE.replace("{ }", "{ runs forever; }", 1)
    _, dep = deployment_of_text(text)
    res = Runtime(dep, {"A": Controller}).run()
    assert res.status is RunStatus.STALLED and res.exit_code == 5
    assert [e.label for e in res.trace][-2:] == ["stop(main.a)", "stop(main)"]

    class Ticking(Controller):
        period = 1.0

    res = Runtime(dep, {"A": Ticking}).run(until=5.0)
    assert res.status is RunStatus.TIMEOUT


class RecordingTransport(EmbeddedTransport):
    """Logs every control message with its sender's view: (what, target, source-or-message)."""

    def __init__(self) -> None:
        super().__init__(SimClock())
        self.log: list[tuple[str, str, object]] = []

    def request(self, target: str, msg: Any) -> Any:
        self.log.append(("request", target, msg))
        return super().request(target, msg)

    def report(self, target: str, msg: Any) -> None:
        self.log.append(("report", target, msg))
        super().report(target, msg)


NESTED = """
controller A(h) { may fail; }
controller B(h) { }
process Inner() { instantiated_processes { a instof A("h"); b instof B("h"); }
                  internal_event_actions { a # b } }
process Mid() { instantiated_processes { i instof Inner(); c instof B("h"); }
                internal_event_actions { i ; c } }
process main() { instantiated_processes { m instof Mid(); d instof B("h"); }
                 internal_event_actions { m , d } }
"""


def test_supervisors_talk_only_to_their_own_children_and_parent() -> None:
    _, dep = deployment_of_text(NESTED)
    tr = RecordingTransport()
    parent = {i.path: (i.parent or "") for i in dep.instances}
    res = Runtime(dep, {"A": EndsAfter, "B": EndsAfter}, transport=tr).run()
    assert res.status is RunStatus.DONE
    kinds = set()
    for what, target, msg in tr.log:
        if what == "request":
            # Init/Start/Stop go from a supervisor (or the runtime, for the root) to its own child.
            kinds.add(type(msg).__name__)
            assert msg.target == target  # type: ignore[attr-defined]
        else:
            # A report travels exactly one level up: from a child to its parent's supervisor.
            assert parent[msg.source] == target, (msg, target)  # type: ignore[attr-defined]
    assert kinds == {"Init", "Start", "Stop"}
    reports_to_root = [m for w, t, m in tr.log if w == "report" and t == "main"]
    assert {m.source for m in reports_to_root} <= {"main.m", "main.d"}  # type: ignore[attr-defined]


class Threaded(Controller):
    """Ends from a worker thread, as a driver callback would."""

    def run(self) -> None:
        import threading

        threading.Timer(0.05, lambda: self.done("from a thread")).start()


def test_wall_clock_run_with_a_controller_ending_from_another_thread() -> None:
    from dcagen.runtime import WallClock

    _, dep = deployment_of_text(ONE)
    res = Runtime(dep, {"A": Threaded}, clock=WallClock(keep_alive=True)).run(until=5.0)
    assert res.status is RunStatus.DONE
    done = next(e for e in res.trace if e.label == "done(main.a)")
    assert 0.04 < done.time < 2.0 and done.value == '"from a thread"'


def test_concurrent_use_binds_the_second_leaf_to_the_running_process() -> None:
    # As the LTS does it: `a, a` starts the one process once; its end ends both leaves.
    text = ONE.replace("internal_event_actions { a }", "internal_event_actions { a, a }")
    _, dep = deployment_of_text(text)
    LOG.clear()
    res = Runtime(dep, {"A": EndsAfter}).run()
    assert res.status is RunStatus.DONE
    assert [e.label for e in res.trace] == [
        "start(main)",
        "start(main.a)",
        "start(main.a)",
        "done(main.a)",
        "done(main)",
    ]
    assert "concurrent use" in res.trace[2].note
    assert LOG.count("run main.a") == 1
