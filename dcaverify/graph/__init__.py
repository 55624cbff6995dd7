"""Graph algorithms on an LTS, one module each, shared by the checks and the logic.

* :mod:`dcaverify.graph.search` — breadth-first trees and shortest paths, backward closure;
* :mod:`dcaverify.graph.scc` — strongly connected components (Tarjan);
* :mod:`dcaverify.graph.reaction` — following a reaction chain to its stable end, or to the
  cycle of a divergent reaction;
* :mod:`dcaverify.graph.analysis` — the derived tables of one LTS (BFS tree from the
  initial state, final and dead-end states, enabled ``done`` events), cached while it lives;
* :mod:`dcaverify.graph.fairness` — weak fairness: the fair events, whether a component
  holds a fair cycle, and one such cycle.

They read :class:`semantics.lts.Lts` directly (its ``out``/``into`` index lists), never a
copy: building a general graph object (networkx) for a large LTS costs more than the
algorithms themselves (measured; see :mod:`dcaverify.graph.scc`).
"""
