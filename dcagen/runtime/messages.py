"""The messages between supervisors and controllers: plain frozen dataclasses.

Every field is ``str``, ``int``, ``float`` or ``bytes`` so that any transport can carry
them between processes (values are JSON text). Addresses are instance paths.

Requests (a reply comes back, :meth:`Transport.request`):

* :class:`Init` → :class:`Ready` — phase one of the start-up: create, wire, confirm.
* :class:`Start` → :class:`Started`, or :class:`Ended` when a group's term ends at once.
* :class:`Stop` → :class:`Stopped`, once everything below the target has stopped.

Reports (one way, :meth:`Transport.report` / :meth:`Transport.event`):

* :class:`Report` — ``done``/``fail`` of a child to its supervisor: from a controller
  (an event from the world) or from a group's supervisor (its term ended).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Init:
    target: str


@dataclass(frozen=True)
class Ready:
    source: str
    ok: int = 1  #: 0 when the target could not be made ready (``reason`` says why)
    reason: str = ""


@dataclass(frozen=True)
class Start:
    target: str
    activation: int  #: counts the target's activations; reports carry it back
    value: str = "null"  #: JSON: the value handed on by ``:`` (``null`` when none)
    #: 1: not a start but a *visit* of the running activation ``activation``: the group's
    #: term had work left behind its walk (``Started.pending``); walk it once more.
    visit: int = 0


@dataclass(frozen=True)
class Started:
    source: str
    #: 1: the group's term has work left behind its walk (only under concurrent use inside
    #: it): the parent must visit it (``Start(visit=1)``) once per leaf bound to it in its
    #: next walk from the root, as §4.2's repeated walk does.
    pending: int = 0


@dataclass(frozen=True)
class Ended:
    """The target group's term ended during its start (an empty term, or only empty groups)."""

    source: str
    ok: int
    value: str = "null"
    reason: str = ""


@dataclass(frozen=True)
class Stop:
    target: str


@dataclass(frozen=True)
class Stopped:
    source: str
    note: str = ""  #: e.g. the exception a controller's ``stop()`` hook raised (the stop still counts)


@dataclass(frozen=True)
class Report:
    """``done(source)`` (``ok=1``, with a JSON value) or ``fail(source)`` (``ok=0``, with a reason)."""

    source: str
    activation: int
    ok: int
    value: str = "null"
    reason: str = ""
    #: A group's report: in which walk of its term from its root (§4.2, 1-based) the term
    #: ended. More than 1 only under concurrent use inside the group; the parent needs it
    #: to meet the group's end at the leaf where the walk from the root meets it.
    walk: int = 1


Request = Init | Start | Stop
Reply = Ready | Started | Ended | Stopped
Message = Init | Ready | Start | Started | Ended | Stop | Stopped | Report
