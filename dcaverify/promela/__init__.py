"""Export an elaborated model to Promela, for cross-checking the verifier with SPIN.

The translation compiles ``docs/language.md`` §4 into one Promela process:

* **Static structure.** Every group instance that a term can start gets a *region*: its
  type's term laid out once (a group's term "is a fresh copy each time the group
  starts", §4.1: the region is reset whenever the group is not running). Node 0 is the
  root instance. Each node has a 2-bit status ``s<i>``: 0 idle, 1 running, 2 ended ✓,
  3 ended ✗. Nothing else is stored: the phase of ``;`` ``:`` ``:;`` is read off the
  left side's status (ended means the right side is active), so the state vector is
  ``2 × nodes`` bits. A chain of one associative operator (``,`` ``;`` ``:``) is laid out
  as a balanced tree, which keeps reactions shallow. Scratch data of a reaction (dirty
  marks, the event chosen) is ``hidden``, outside the state vector.
* **Canonical configurations.** The descendants of an ended node are reset, and so is
  a group's region when the group ends or stops. This is the configuration encoding of
  :mod:`semantics.terms`, so the number of states SPIN stores is the number of *stable*
  configurations of :func:`semantics.explore.explore` (the root's two final states
  included), plus the idle initial state, plus one state per deadlock (below).
* **Run to completion.** The main ``do`` loop offers each controller event of §4.3 (the
  controller runs; its termination clause allows ``done`` and every input it ``needs``
  is fed, §4.4; ``may fail`` allows ``fail``) and the first reaction. One ``atomic``
  block picks an enabled event and then runs the complete §4.2 reaction in one
  ``d_step`` (in several inside the same block when it has more branches than SPIN
  allows in one, :data:`MAX_BRANCHES`): the leaves the event ends are marked dirty up
  to the root and ``react`` walks the dirty part from the root until nothing is pending
  (one rule per operator, aborts as post-order ``stop`` s). SPIN stores no state inside
  an atomic block, so each controller event with its whole reaction is one SPIN
  transition.
* **Deadlock = invalid end state.** The loop head carries an ``end`` label, so a stable
  configuration with no enabled event is a *valid* end state: the root has ended, or
  no running controller waits on an unfed input (only ``runs forever`` controllers are
  left: non-termination, not deadlock, §4.6). One more option fires exactly in the
  §4.6 deadlocks (no event enabled, the root running, some running controller blocked
  on an input that is not fed) and moves to ``false``, away from any end label: SPIN
  reports an "invalid end state" there. (Whether a blocked ``may terminate``
  controller counts is :func:`export`'s ``may_terminate_blocks``.)
* **Labels.** Each reaction ``printf`` s its §3 labels in §4.2 order (``LBL start(x)``), so a
  SPIN trail replayed with ``spin -t`` reads as a DCA trace; ``pan`` skips ``printf``
  while verifying, so this costs nothing.

Points that §4 leaves open are decided as :mod:`semantics.rules` decides them:
*concurrent use* — an instance is one process; a leaf that starts a running instance
is bound to it (a group's term is not restarted), and every event of the process
(``done``, ``fail``, ``stop``) ends every leaf bound to it; ``P # Q`` whose two sides end
in one reaction is won by ``P``. A ``P :; Q`` whose sides both end as soon as they start
reacts for ever (:mod:`semantics.rules` makes it a cycle of non-stable states): the
export says so in a comment and in :attr:`PromelaExport.divergent`, and the reaction
trips an ``assert`` after a bound on restarts (SPIN reports an assertion violation, not
a hang).

The translation is three modules: :mod:`~dcaverify.promela.layout` (the static structure:
regions and nodes), :mod:`~dcaverify.promela.reaction` (the Promela code of §4.2's
rules), :mod:`~dcaverify.promela.export` (declarations, events and the main loop).
"""

from __future__ import annotations

from dcaverify.promela.export import PromelaExport, export, to_promela
from dcaverify.promela.layout import PromelaError

__all__ = ["PromelaError", "PromelaExport", "export", "to_promela"]
