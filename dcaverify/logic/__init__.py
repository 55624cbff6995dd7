"""The verifier's temporal logic: model checker and patterns, over the front end's formulas.

The formulas themselves (action, regular and state formulas, frozen) and their parser
belong to the front end, :mod:`semantics.formula`, because elaboration parses and
validates every ``formula "…"`` property once; this package decides them on an LTS.

* :mod:`dcaverify.logic.checker`  — ``ModelChecker(lts).sat(f)``, ``counterexample``;
* :mod:`dcaverify.logic.patterns` — the spec's property patterns: translations and direct checks.

``parse_formula`` is re-exported for callers that check a formula given on a command line.
"""

from dcaverify.logic.checker import ModelChecker, counterexample
from semantics.formula.parse import FormulaError, Origin, parse_formula
from semantics.formula.syntax import show

__all__ = ["FormulaError", "ModelChecker", "Origin", "counterexample", "parse_formula", "show"]
