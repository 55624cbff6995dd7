"""``dca sim SPEC|TERM``: the animator — pick the next controller event, watch the reaction.

After each reaction it prints every step of it with the rule of the semantics that
produced it, the term tree with every node's status, the events possible now (numbered)
and the running controllers that cannot end, with the reason. Then it reads a choice:

* a number (``2``) or an event (``done(b)``) — do it;
* ``u`` (``undo``) — take the last event back;  ``t`` (``tree``) — print the tree again;
* ``q`` (``quit``), or the end of the input — stop;  ``h`` (``help``, ``?``) — this list.

``--script 'done(a); 2; u'`` (or ``--script FILE``, one choice a line, ``#`` comments) gives
the choices in advance and prints the same transcript, each choice echoed after the
prompt: for exercises and tests. Without ``--script`` and with an input that is not a
terminal, the choices are read from it, one a line, the same way. ``--svg FILE`` (and
``--png``) draws the LTS after every step with the current state highlighted and the run
so far marked; a ``{n}`` in FILE numbers one picture per step.

The core is :class:`dcaverify.animate.Session`; this module only prints and reads.
Exit codes: 0 the session ended normally, 2 bad input (a spec error, a script choice
that is not possible), 3 internal error, 130 interrupted.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator
from typing import TextIO

from dcacli.exitcodes import ExitCode
from dcacli.guard import Outcome
from dcacli.operand import add_behaviour_arguments, model_of, suffix_help
from dcacli.options import add_max_states
from dcacli.registry import Subcommand
from dcaverify.abstraction import View, view
from dcaverify.animate import Node, Reaction, Session, SessionError
from dcaverify.draw import Drawing, Options, PictureError, to_dot, trace_path, write_picture
from semantics.explore import explore

__all__ = ["COMMAND", "print_reaction", "print_state", "tree_lines"]

HELP = "choose: a number or an event such as done(a); u undo; t tree; q quit; h help"

_STATUS = {"idle": "idle", "running": "running", "ok": "ended ✓", "failed": "ended ✗"}


def tree_lines(node: Node) -> list[str]:
    """The term tree with statuses, one node a line (iterative)."""
    lines: list[str] = []
    stack: list[tuple[Node, str, str]] = [(node, "", "")]
    while stack:
        n, lead, rest = stack.pop()
        status = "·" if n.over else _STATUS[n.status]
        where = f"  ({n.where})" if n.where else ""
        kind = "  group" if n.is_group and lead else ""
        lines.append(f"{lead}{n.text}  [{status}]{kind}{where}")
        for i in range(len(n.children) - 1, -1, -1):
            last = i == len(n.children) - 1
            stack.append(
                (n.children[i], rest + ("└── " if last else "├── "), rest + ("    " if last else "│   "))
            )
    return lines


def print_reaction(r: Reaction, out: TextIO) -> None:
    """Every step of a reaction with its rule."""
    width = max((len(s.label or "·") for s in r.steps), default=1)
    for s in r.steps:
        where = f"  [{s.where}]" if s.where else ""
        print(f"    {s.label or '·':<{width}}  {s.rule}{where}", file=out)
    if r.diverged:
        print("    … the reaction never ends: it repeats for ever (a livelock)", file=out)


def print_state(s: Session, out: TextIO, tree: bool = True) -> None:
    """Where the session is: the state, the tree, the events and what is blocked."""
    where = f"state {s.state}" if s.state is not None else "stable configuration"
    if s.diverged:
        print(f"{where}: the reaction diverges, nothing more can happen", file=out)
    elif s.ended:
        print(f"{where}: the run has ended ({'done' if s.root_status == 'ok' else 'fail'}(main))", file=out)
    else:
        print(f"{where}, after {s.depth} event{'s' if s.depth != 1 else ''}", file=out)
    if tree:
        for line in tree_lines(s.tree()):
            print(f"  {line}", file=out)
    events = s.events
    if events:
        print("events:", file=out)
        for e in events:
            print(f"  {e.number:>2}  {e.label}", file=out)
    elif not s.ended and not s.diverged:
        print("events: none — a deadlock or a run that cannot go on", file=out)
    blocked = s.blocked
    if blocked:
        print("blocked:", file=out)
        for b in blocked:
            print(f"      {b.instance}: {b.reason}", file=out)


def _script(text: str) -> Iterator[str]:
    """The choices of a ``--script``: a file's lines, or ``;``-separated text."""
    if os.path.isfile(text):
        with open(text, encoding="utf-8") as f:
            body = f.read()
        items = body.splitlines()
    else:
        items = text.split(";")
    for item in items:
        item = item.split("#", 1)[0].strip()
        if item:
            yield item


def _lines(stream: TextIO, out: TextIO, prompt: bool) -> Iterator[str]:
    while True:
        if prompt:
            out.write("> ")
            out.flush()
        line = stream.readline()
        if not line:
            if prompt:
                out.write("\n")
            return
        yield line.strip()


class _Pictures:
    def __init__(self, args: argparse.Namespace, session: Session, title: str) -> None:
        self.targets = [(p, f) for p, f in ((args.svg, "svg"), (args.png, "png")) if p]
        self.session = session
        self.title = title
        self.count = 0

    def draw(self) -> None:
        s = self.session
        if not self.targets or s.lts is None:
            return
        v = view(s.lts, View.EXACT, lambda label: _relative(label, s.root))
        path, end = trace_path(v.lts, s.trace, weak=False)
        opts = Options(
            highlight=s.state if s.state is not None else end, marked=frozenset(path), title=self.title
        )
        text = to_dot(Drawing.of(v), opts)
        for target, fmt in self.targets:
            write_picture(text, target.replace("{n}", str(self.count)), fmt)  # type: ignore[arg-type]
        self.count += 1


def _relative(label: str, root: str) -> str:
    kind, paren, rest = label.partition("(")
    path = rest[:-1]
    if paren and path.startswith(root + "."):
        return f"{kind}({path[len(root) + 1 :]})"
    if paren and path == root:
        return f"{kind}(main)"
    return label


def _do(s: Session, choice: str, out: TextIO, tree: bool) -> str | None:
    """One choice; ``"quit"`` to stop, an error message for a choice that is not possible."""
    c = choice.strip()
    low = c.lower()
    if low in ("q", "quit", "exit"):
        return "quit"
    if low in ("h", "help", "?"):
        print(HELP, file=out)
        return None
    if low in ("t", "tree"):
        for line in tree_lines(s.tree()):
            print(f"  {line}", file=out)
        return None
    try:
        if low in ("u", "undo"):
            s.undo()
            print("undone: back to", file=out)
        elif c.isdigit():
            print(f"{s.events[int(c) - 1].label if 0 < int(c) <= len(s.events) else c}:", file=out)
            print_reaction(s.step(int(c)), out)
        else:
            print(f"{c}:", file=out)
            print_reaction(s.fire(c), out)
    except SessionError as e:
        return str(e)
    print_state(s, out, tree)
    return None


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("operand", metavar="SPEC|TERM", help="a .dca file, or an inline term such as 'a , b? ; c'")
    p.add_argument("--root", help="the root to animate (default: the spec's first)")
    p.add_argument(
        "--script",
        metavar="CHOICES|FILE",
        help="the choices in advance: 'done(a); 2; u' or a file with one a line; prints the transcript",
    )
    p.add_argument("--no-tree", action="store_true", help="do not print the term tree after each step")
    p.add_argument(
        "--svg", metavar="FILE", help="draw the LTS after each step, the current state highlighted"
    )
    p.add_argument("--png", metavar="FILE", help="the same as PNG ({n} in FILE: one picture per step)")
    add_max_states(p, 100_000, "explore at most N states to number the states (and draw them)")
    add_behaviour_arguments(p)
    p.epilog = (
        "examples: dca sim 'a , b ; c # d'\n"
        "          dca sim 'a? # b!' --script 'fail(b)'\n\n"
        f"{HELP}\n\n{suffix_help()}\n\n{p.epilog or ''}"
    )


def run(args: argparse.Namespace, outcome: Outcome) -> int:
    out = sys.stdout
    model = model_of(args)
    if model is None:
        return outcome.settle(ExitCode.SPEC_ERRORS)
    root = args.root or (model.roots[0] if model.roots else None)
    if root is None or root not in model.roots:
        known = ", ".join(model.roots) or "none"
        print(f"error: no root {args.root!r} to animate (roots: {known})", file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    lts = explore(model, root, max_states=args.max_states)
    session = Session(model, root, lts)
    tree = not args.no_tree
    pictures = _Pictures(args, session, args.operand)
    print(f"dca sim: {args.operand}   ({HELP})", file=out)
    print("the first reaction:", file=out)
    print_reaction(session.last, out)
    print_state(session, out, tree)
    try:
        pictures.draw()
        if args.script is not None:
            for i, choice in enumerate(_script(args.script), 1):
                print(f"> {choice}", file=out)
                said = _do(session, choice, out, tree)
                if said == "quit":
                    break
                if said is not None:
                    print(f"error: script choice {i} ({choice!r}): {said}", file=sys.stderr)
                    return outcome.settle(ExitCode.SPEC_ERRORS)
                pictures.draw()
            return outcome.settle(ExitCode.OK)
        interactive = sys.stdin.isatty()
        for choice in _lines(sys.stdin, out, prompt=interactive):
            if not interactive:
                print(f"> {choice}", file=out)
            if not choice:
                continue
            said = _do(session, choice, out, tree)
            if said == "quit":
                break
            if said is not None:
                print(f"  {said}", file=out)
                if not interactive:
                    return outcome.settle(ExitCode.SPEC_ERRORS)
                continue
            pictures.draw()
    except PictureError as e:
        print(str(e), file=sys.stderr)
        return outcome.settle(ExitCode.SPEC_ERRORS)
    return outcome.settle(ExitCode.OK)


COMMAND = Subcommand(
    "sim",
    "animate a spec or a term: pick each controller event, see each reaction step's rule",
    configure,
    run,
    (ExitCode.OK, ExitCode.SPEC_ERRORS, ExitCode.INTERNAL, ExitCode.INTERRUPTED),
)
