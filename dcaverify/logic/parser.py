"""The formula parser, defined by the front end in :mod:`semantics.formula.parse`.

Re-exported here for the verifier's callers; elaboration already parses and validates
every ``formula "…"`` property of a spec (E0212), so checks read
:attr:`semantics.model.PropertyDecl.formula` instead of parsing again.
"""

from semantics.formula.parse import FormulaError, Origin, check_formula, parse_formula

__all__ = ["FormulaError", "Origin", "check_formula", "parse_formula"]
