"""Bisimulation algorithms on generic LTSs, one module per algorithm (as mCRL2's ``detail/``).

* :mod:`~dcaverify.bisim.generic` — :class:`GenericLts` (string labels, ``tau`` internal);
* :mod:`~dcaverify.bisim.refine` — signature refinement, plain (with its splitter
  history) and incremental;
* :mod:`~dcaverify.bisim.strong` — strong bisimulation signatures;
* :mod:`~dcaverify.bisim.branching` — (divergence-preserving) branching bisimulation;
* :mod:`~dcaverify.bisim.formula` — distinguishing modal formulas and their checker;
* :mod:`~dcaverify.bisim.explain` — counterexamples: distinguishing traces and formulas.

The public entry points are in :mod:`dcaverify.minimise`.
"""
