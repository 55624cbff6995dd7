"""The checks of the language reference (§4.6), one module each, and user properties.

Every check is ``check_X(model, lts) -> list[CheckResult]``; a check that finds nothing
returns one ``pass`` result (``warn`` on a partial LTS), so every check that ran appears
in the report. :mod:`dcaverify.verify` runs them and returns a
:class:`~dcaverify.verify.VerifyReport` that carries everything a report needs; the
commands that print or export it live in :mod:`dcacli`.
"""
