"""The animator's core: a run of a spec one controller event at a time, each reaction step
with the rule of the semantics that produced it (:mod:`dcaverify.animate.session`,
:mod:`dcaverify.animate.trace`). User interfaces (``dca sim``, a browser page) drive a
:class:`Session`; nothing here prints."""

from dcaverify.animate.session import Blocked, Event, Node, Reaction, Session, SessionError
from dcaverify.animate.trace import Step

__all__ = ["Blocked", "Event", "Node", "Reaction", "Session", "SessionError", "Step"]
