"""``dca studio``: the browser playground — an editor with live diagnostics, the term tree,
the animator, the LTS drawing following the animation, and equivalence of two terms.

:mod:`~dcacli.studio.api` is what the page asks for, as plain functions over JSON-ready
dictionaries (testable without a browser); :mod:`~dcacli.studio.server` serves the page
(``static/``, package data: nothing is fetched from the network) and those answers over
HTTP on 127.0.0.1; :mod:`~dcacli.studio.command` is the subcommand.
"""

from dcacli.studio.api import Studio, StudioError

__all__ = ["Studio", "StudioError"]
