"""The logic of ``formula "…"`` properties, read by the front end.

* :mod:`semantics.formula.syntax` — action, regular and state formulas (frozen);
* :mod:`semantics.formula.parse`  — ``parse_formula(text, origin) -> Formula``, located errors;
* :mod:`semantics.formula.paths`  — instance patterns made absolute and matched.

Elaboration parses and validates every formula once (E0212 syntax, E0210 a pattern that
names no instance) and stores the resolved formula in
:attr:`semantics.model.PropertyDecl.formula`; the verifier (:mod:`dcaverify.logic`)
checks it on the LTS.
"""

from semantics.formula.parse import FormulaError, Origin, parse_formula
from semantics.formula.syntax import Formula, show

__all__ = ["Formula", "FormulaError", "Origin", "parse_formula", "show"]
