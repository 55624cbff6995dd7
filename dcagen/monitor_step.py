"""Online monitoring without the stored LTS: step the semantics as the run goes.

:class:`StepMonitor` is a trace sink with the contract of
:class:`dcagen.monitor.LtsMonitor` — every label the runtime emits must be a move of the
spec's LTS from where the run is, the first one that is not is a
:class:`~dcagen.monitor.Violation` and ``on_violation`` is called — but it holds one
configuration instead of the LTS: the current stable configuration of the semantics
(:mod:`semantics.terms`), and the chain of labels its last reaction emitted. A controller
event is allowed when the semantics enables it there (§4.3, by the explorers' own rule,
:func:`semantics.enabled.controller_events`: a running controller that may end and whose
needed inputs are fed does ``done``; one that ``may fail`` does ``fail``);
its reaction is computed by the semantics' own reactor
(:class:`semantics.rules.Reactor`, the rules the explorers build every LTS from), and the
labels that follow must be exactly that reaction's, in order. A reaction that never ends
(:class:`~semantics.rules.Divergence`) is followed as the LTS follows it: its labels
from the cycle's start repeat for ever. So on every run both monitors accept the same
labels and stop at the same one (``tests/runtime/test_monitor_step.py`` checks it on
random traces with injected violations).

Why step the semantics rather than monitor each supervisor against its group's minimised
behaviour, as the compositional engine decides the checks: a group's behaviour at its
interface depends on its context (which inputs are fed, through which connection sets;
which instances and resources it shares), and monitoring supervisors one by one is exact
only where the operands are independent, so it would need the compositional engine's
per-context behaviours and a second, weaker notion of violation for the rest. The
semantics is exact everywhere and costs, per event, one reaction over the active part of
the term (the reactor walks only the path the event dirtied) plus a look-up of the
event's inputs: memory is one configuration whatever the size of the LTS — a fleet of 100
door systems or the tidy-up task with 1,000 objects is monitored as cheaply as one.
"""

from __future__ import annotations

from collections.abc import Callable

from dcagen.monitor import Violation
from dcagen.runtime import EventKind, TraceEvent
from semantics.enabled import controller_events, stable_events
from semantics.lts import Label, LabelKind
from semantics.model import Model
from semantics.rules import Divergence, Emitted, Reactor
from semantics.terms import OK, RUNNING, Feed, build_layout

__all__ = ["StepMonitor"]

#: How many allowed moves a violation lists (it counts them all).
LISTED = 12


class _Fed:
    """The inputs fed in ``config`` (§4.4), answered port by port through ``feeds`` (the
    connections that can feed each input): the container of fed inputs that
    :func:`semantics.enabled.controller_events` asks for the ports a controller needs,
    so that checking one event costs its own inputs, not every connection of the spec."""

    __slots__ = ("config", "feeds")

    def __init__(self, feeds: dict[str, list[Feed]], config: bytes) -> None:
        self.feeds = feeds
        self.config = config

    def __contains__(self, port: object) -> bool:
        return isinstance(port, str) and any(f.live(self.config) for f in self.feeds.get(port, ()))


class StepMonitor:
    """Follows the semantics of ``model`` from ``root`` (default: its first root) with the
    labels of a run (see the module docs)."""

    HISTORY = 12

    def __init__(
        self, model: Model, root: str | None = None, on_violation: Callable[[Violation], None] | None = None
    ) -> None:
        if root is None:
            if not model.roots:
                raise ValueError("the model has no root process to monitor")
            root = model.roots[0]
        lay = self.layout = build_layout(model, root)
        self._reactor = Reactor(lay)
        self._index = {p: i for i, p in enumerate(lay.instances)}
        self._feeds: dict[str, list[Feed]] = {}
        for f in lay.feeds:
            self._feeds.setdefault(f.port, []).append(f)
        self.violation: Violation | None = None
        self.active = True
        self.checked = 0
        self.events = 0  #: controller events followed
        self.on_violation = on_violation
        self._history: list[str] = []
        self.config = bytes(lay.size)
        # the labels still expected of the current reaction, and where a divergent one loops
        self._chain: list[str] = []
        self._at = 0
        self._loop: int | None = None
        self._react(None)

    # ------------------------------------------------------------ the semantics
    def _label(self, e: Emitted) -> str:
        return str(Label(e[0], self.layout.instances[e[1]]))

    def _react(self, event: tuple[int, bool] | None) -> None:
        """Run the first reaction (``event`` ``None``) or the reaction to a controller event
        from the current configuration; the labels it emits become the expected chain."""
        r = self._reactor
        try:
            self.config = r.initial() if event is None else r.event(self.config, *event)
            self._loop = None
        except Divergence as dv:
            self._loop = dv.cycle_start
        self._chain = [self._label(e) for e in r.labels]
        self._at = 0

    def _running(self, inst: int) -> bool:
        return any(self.config[m] == RUNNING for m in self.layout.inst_leaves[inst])

    def _fed(self) -> _Fed:
        return _Fed(self._feeds, self.config)

    def _enabled(self, inst: int, ok: bool) -> bool:
        """Whether controller ``inst`` may do ``done`` (``ok``) or ``fail`` now (§4.3)."""
        if self.config[0] != RUNNING or not self._running(inst):
            return False
        done, fail, _blocked = controller_events(self.layout, inst, self._fed())
        return done if ok else fail

    def allowed(self) -> list[str]:
        """Every label the spec allows next, in the explorer's order."""
        if self._at < len(self._chain):
            return [self._chain[self._at]]
        if self._loop is not None or self.config[0] >= OK:
            return []
        lay = self.layout
        st = stable_events(lay, lay.running(self.config), self._fed())
        return [str(Label(LabelKind.DONE if ok else LabelKind.FAIL, lay.instances[x])) for x, ok in st.events]

    # ------------------------------------------------------------ the sink
    def _fits(self, ev: TraceEvent) -> bool:
        if self._at < len(self._chain):
            if ev.label != self._chain[self._at]:
                return False
            self._at += 1
            if self._at == len(self._chain) and self._loop is not None:
                self._at = self._loop  # a reaction that never ends repeats its cycle
            return True
        if self._loop is not None or ev.kind not in (EventKind.DONE, EventKind.FAIL):
            return False
        inst = self._index.get(ev.instance)
        ok = ev.kind is EventKind.DONE
        if inst is None or not self._enabled(inst, ok):
            return False
        self.events += 1
        self._react((inst, ok))
        return True

    def __call__(self, ev: TraceEvent) -> None:
        if not self.active or self.violation is not None:
            return
        if not self._fits(ev):
            allowed = self.allowed()
            n = f"{self.events:,} controller event{'s' if self.events != 1 else ''}"
            where = f"the {'reaction' if self._at < len(self._chain) else 'configuration'} after {n}"
            self.violation = Violation(
                ev,
                None,
                tuple(allowed[:LISTED]),
                tuple(self._history[-self.HISTORY :]),
                where=where,
                allowed_total=len(allowed),
            )
            if self.on_violation is not None:
                self.on_violation(self.violation)
            return
        self.checked += 1
        self._history.append(f"{ev.time:12.6f}  {ev.label}")
        if len(self._history) > 4 * self.HISTORY:
            del self._history[: -self.HISTORY]
