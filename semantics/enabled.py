"""Controller events of a stable configuration and its state annotations (``docs/language.md`` §4.3).

The one statement of the rule every engine applies between reactions: in a stable
configuration a running controller ``x`` may do

* ``done(x)`` if its type ``terminates`` or ``may terminate`` and every input it ``needs``
  is fed (§4.4); if its type may end but a needed input is not fed, ``x`` is *blocked*;
* ``fail(x)`` if its type ``may fail``.

:func:`controller_events` decides it for one controller; :func:`stable_events` lists the
events of a whole configuration in the explorers' order (controllers in pre-order of the
instance tree, ``done`` before ``fail``), which is the order of a stable state's outgoing
controller events in every LTS and the numbering of the animator's events;
:func:`annotate` gives a stable state's :class:`~semantics.lts.StateInfo` (running,
enabled, blocked, fed) together with those events; :func:`event_pos` is the term
position a controller event's transition carries. The reference explorer, the fast one
(which memoises :func:`annotate` per running set and fed inputs), the reduced explorer of
:mod:`dcaverify.compose.por`, the animator and the stepping monitor all call these, so
they cannot disagree about what may happen next.

Which inputs are fed is the caller's to say (a set, or any container answering ``port
in fed``): the explorers compute the whole set (:meth:`semantics.terms.Layout.fed`), the
monitor answers port by port (:meth:`semantics.terms.Feed.live`).
"""

from __future__ import annotations

from collections.abc import Container, Iterable, Mapping
from dataclasses import dataclass

from semantics.lts import RootStatus, StateInfo
from semantics.terms import FAILED, IDLE, OK, RUNNING, Layout

__all__ = [
    "ROOT_STATUS",
    "ControllerEvent",
    "StableEvents",
    "annotate",
    "controller_events",
    "event_pos",
    "stable_events",
]

#: The root status of a configuration, by the status code of its node 0.
ROOT_STATUS: Mapping[int, RootStatus] = {
    IDLE: RootStatus.IDLE,
    RUNNING: RootStatus.RUNNING,
    OK: RootStatus.DONE,
    FAILED: RootStatus.FAILED,
}

#: A controller event: the instance's index in :attr:`Layout.instances`, and ``True`` for
#: ``done`` / ``False`` for ``fail``.
ControllerEvent = tuple[int, bool]

_EMPTY: frozenset[str] = frozenset()


def controller_events(lay: Layout, x: int, fed: Container[str]) -> tuple[bool, bool, bool]:
    """Whether running instance ``x`` may do ``done`` and ``fail`` in a stable configuration
    whose fed inputs are ``fed``, and whether it is blocked (its type may end but an input
    it needs is not fed). A group does neither: its ends come from its term."""
    if lay.inst_is_group[x]:
        return False, False, False
    done = blocked = False
    if lay.can_done[x]:
        done = all(p in fed for p in lay.needs[x])
        blocked = not done
    return done, lay.may_fail[x], blocked


@dataclass(frozen=True)
class StableEvents:
    """The controller events of a stable configuration, in the explorers' order, and the
    controllers that may do ``done`` (``enabled``) or are ``blocked``, in pre-order."""

    events: tuple[ControllerEvent, ...]
    enabled: tuple[int, ...]
    blocked: tuple[int, ...]


def stable_events(lay: Layout, running: Iterable[int], fed: Container[str]) -> StableEvents:
    """The events of a stable configuration whose running instances are ``running`` (indices,
    in pre-order: :meth:`Layout.running`) and whose fed inputs are ``fed``."""
    events: list[ControllerEvent] = []
    enabled: list[int] = []
    blocked: list[int] = []
    for x in running:
        done, fail, stuck = controller_events(lay, x, fed)
        if done:
            enabled.append(x)
            events.append((x, True))
        elif stuck:
            blocked.append(x)
        if fail:
            events.append((x, False))
    return StableEvents(tuple(events), tuple(enabled), tuple(blocked))


def annotate(
    lay: Layout,
    root: int,
    running: frozenset[str],
    fed: frozenset[str],
    index: Mapping[str, int],
) -> tuple[StateInfo, tuple[ControllerEvent, ...]]:
    """The annotation of a stable state whose node 0 has status code ``root``, whose running
    instances are the paths ``running`` and whose fed inputs are ``fed`` (``index`` maps a
    path to its instance index), and its controller events (none once the root has ended).
    The :class:`StateInfo` holds ``running`` and ``fed`` themselves, so that a caller that
    interns them shares them between states."""
    st = stable_events(lay, sorted(index[p] for p in running), fed)
    names = lay.instances
    info = StateInfo(
        stable=True,
        root=ROOT_STATUS[root],
        running=running,
        enabled=frozenset(names[x] for x in st.enabled) if st.enabled else _EMPTY,
        blocked=frozenset(names[x] for x in st.blocked) if st.blocked else _EMPTY,
        fed=fed,
    )
    return info, st.events if root == RUNNING else ()


def event_pos(lay: Layout, config: bytes, x: int) -> int | None:
    """The term position of a controller event of ``x`` in ``config``: that of the first
    leaf bound to ``x`` that runs (``None`` if none has a position)."""
    return next((lay.pos[m] for m in lay.inst_leaves[x] if config[m] == RUNNING), None)
