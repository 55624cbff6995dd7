"""The verifier's temporal logic: model checker and patterns, over the front end's formulas.

* :mod:`dcaverify.logic.syntax`   — action, regular and state formulas (frozen), re-exported
  from :mod:`semantics.formula.syntax` (elaboration parses and validates the formulas);
* :mod:`dcaverify.logic.parser`   — ``parse_formula(text, origin) -> Formula``, located errors,
  re-exported from :mod:`semantics.formula.parse`;
* :mod:`dcaverify.logic.checker`  — ``ModelChecker(lts).sat(f)``, ``counterexample``;
* :mod:`dcaverify.logic.patterns` — the spec's property patterns: translations and direct checks.
"""

from dcaverify.logic.checker import ModelChecker, counterexample
from dcaverify.logic.parser import FormulaError, Origin, parse_formula
from dcaverify.logic.syntax import show

__all__ = ["FormulaError", "ModelChecker", "Origin", "counterexample", "parse_formula", "show"]
