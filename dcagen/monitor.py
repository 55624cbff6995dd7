"""Online monitoring of a run against the verified LTS.

:class:`LtsMonitor` is a trace sink: it follows the LTS label by label from its
initial state. Every label the runtime emits must be a transition of the current
state: a controller event (``done``/``fail`` of a controller) must be one the LTS
enables in the current stable configuration, and every label of the reaction that
follows must be exactly the next one of the LTS chain (the embedded runtime emits the
order §4.2 prescribes, so stops inside an abort burst are matched exactly too). On the
first label that does not fit, the monitor records a :class:`Violation` and calls
``on_violation`` (``dca run`` halts the run there); it ignores everything after.

A spec whose flat LTS is too large to hold (decided by the compositional engine) is
monitored by :class:`dcagen.monitor_step.StepMonitor` instead, which computes the same
moves from the semantics as the run goes and reports the same :class:`Violation`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from dcagen.runtime import TraceEvent
from semantics.lts import Lts


@dataclass(frozen=True)
class Violation:
    """The first event the LTS does not allow, where it happened, and what was allowed.
    ``state`` is the LTS state (``None`` from a monitor that holds no LTS: ``where`` then
    says where the run was); ``allowed_total`` counts the allowed moves when ``allowed``
    lists only the first ones."""

    event: TraceEvent
    state: int | None
    allowed: tuple[str, ...]
    history: tuple[str, ...]  #: the labels before it (the last ones)
    where: str = ""
    allowed_total: int = 0

    def report(self) -> str:
        allowed = ", ".join(self.allowed) if self.allowed else "nothing (the LTS has no move here)"
        more = self.allowed_total - len(self.allowed)
        if more > 0:
            allowed += f" and {more:,} more"
        place = f"LTS state {self.state}" if self.state is not None else self.where or "the run"
        lines = [
            f"monitor: event #{self.event.seq} {self.event.label} at t={self.event.time:.6f} "
            "is not allowed by the verified LTS",
            f"  {place} allows: {allowed}",
        ]
        if self.event.reason:
            lines.append(f"  reason given: {self.event.reason}")
        if self.history:
            lines.append("  the run so far (last events):")
            lines.extend(f"    {h}" for h in self.history)
        lines.append(
            "  the implementation does what the spec does not say it may (e.g. a controller "
            "that fails but is not declared `may fail`, or ends although it `runs forever`)"
        )
        return "\n".join(lines)


class LtsMonitor:
    """Follows ``lts`` with the labels of a run (see the module docs)."""

    HISTORY = 12

    def __init__(self, lts: Lts, on_violation: Callable[[Violation], None] | None = None) -> None:
        self.lts = lts
        self.state = lts.initial
        self.violation: Violation | None = None
        self.active = True
        self.checked = 0
        self.on_violation = on_violation
        self._history: list[str] = []
        # label text -> destination, per state, built lazily
        self._moves: dict[int, dict[str, int]] = {}

    def moves(self, state: int) -> dict[str, int]:
        m = self._moves.get(state)
        if m is None:
            m = {}
            for ti in self.lts.out[state]:
                t = self.lts.transitions[ti]
                m.setdefault(str(t.label), t.dst)
            self._moves[state] = m
        return m

    def __call__(self, ev: TraceEvent) -> None:
        if not self.active or self.violation is not None:
            return
        label = ev.label
        nxt = self.moves(self.state).get(label)
        if nxt is None:
            self.violation = Violation(
                ev, self.state, tuple(sorted(self.moves(self.state))), tuple(self._history[-self.HISTORY :])
            )
            if self.on_violation is not None:
                self.on_violation(self.violation)
            return
        self.checked += 1
        self.state = nxt
        self._history.append(f"{ev.time:12.6f}  {label}")
        if len(self._history) > 4 * self.HISTORY:
            del self._history[: -self.HISTORY]
