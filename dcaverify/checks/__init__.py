"""The checks of ``shared/dca-language.md`` §4.6, one module each, and user properties.

Every check is ``check_X(model, lts) -> list[CheckResult]``; a check that finds nothing
returns one ``pass`` result (``warn`` on a partial LTS), so every check that ran appears
in the report. :mod:`dcaverify.verify` runs them.
"""
