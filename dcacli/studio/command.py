"""``dca studio [SPEC]``: serve the browser playground on 127.0.0.1 and print its address.

The editor starts with SPEC's text (or an example term); the server runs until Ctrl-C
(exit 130, as every command interrupted). ``--port N`` pins the port (default: a free one
the system picks); ``--open`` also opens the page in the default browser. Everything the
page needs is served from the package (``dcacli/studio/static``): it works offline.
Exit codes: 0 served and stopped, 2 bad input (SPEC unreadable, the port taken).
"""

from __future__ import annotations

import argparse
import sys
import webbrowser

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.registry import Subcommand
from dcacli.studio.api import Studio
from dcacli.studio.server import EXAMPLE, make_server

__all__ = ["COMMAND"]


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", metavar="SPEC", help="a .dca file to start the editor with")
    p.add_argument("--port", type=int, default=0, help="the port to serve on (default: a free one)")
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    examples = "examples: dca studio\n          dca studio examples/tidy_up.dca --port 8765"
    p.epilog = f"{examples}\n\n{p.epilog or ''}"


def run(args: argparse.Namespace, outcome: Outcome) -> int:
    initial = {"text": EXAMPLE, "file": "<editor>"}
    if args.spec is not None:
        try:
            with open(args.spec, encoding="utf-8") as f:
                initial = {"text": f.read(), "file": args.spec}
        except OSError as e:
            print(f"error: cannot read {args.spec}: {e.strerror}", file=sys.stderr)
            return outcome.settle(ExitCode.SPEC_ERRORS)
    try:
        server = make_server(Studio(), initial, args.port)
    except OSError as e:
        print(f"error: cannot serve on 127.0.0.1:{args.port}: {e.strerror}", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    print(f"DCA studio on {server.url}  (Ctrl-C stops it)", flush=True)
    if args.open:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    finally:
        server.server_close()
    return outcome.settle(ExitCode.OK)


COMMAND = Subcommand(
    "studio",
    "the browser playground: editor, term tree, animator, LTS drawing, equivalence",
    configure,
    run,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
