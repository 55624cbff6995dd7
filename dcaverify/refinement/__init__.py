"""Refinement and trace equivalence on generic LTSs, as FDR checks them.

* :mod:`~dcaverify.refinement.normal` — normalisation: the subset construction over
  τ-closures, with each node's acceptances and divergence;
* :mod:`~dcaverify.refinement.check` — ``SPEC ⊑ IMPL`` in the traces, stable failures and
  failures-divergences models, and (weak) trace equivalence, each with a replayed
  counterexample.
"""

from dcaverify.refinement.check import (
    Counterexample,
    RefinementModel,
    RefinementResult,
    TraceKind,
    TraceResult,
    Violation,
    confirm,
    refines,
    trace_equivalent,
)
from dcaverify.refinement.normal import Normaliser, divergent_states

__all__ = [
    "Counterexample",
    "Normaliser",
    "RefinementModel",
    "RefinementResult",
    "TraceKind",
    "TraceResult",
    "Violation",
    "confirm",
    "divergent_states",
    "refines",
    "trace_equivalent",
]
