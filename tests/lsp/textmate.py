"""A small TextMate tokenizer for the tests of ``editors/dca.tmLanguage.json``.

It runs a grammar the way VS Code's engine (vscode-textmate) does, for the rules that grammar
uses: a line at a time (each with its ``\\n``), a stack of open ``begin``/``end`` rules; at each
position the leftmost match among the open rule's ``end`` and its ``patterns`` (includes of
``#name`` and ``$self`` flattened), the ``end`` winning a tie and then the earlier pattern;
``name``, ``contentName``, ``captures``, ``beginCaptures`` and ``endCaptures``. The regular
expressions are compiled by Oniguruma (onigurumacffi), the engine TextMate grammars are
written for. A rule key it does not implement is an error, so it cannot silently differ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import onigurumacffi

_RULE_KEYS = {
    "match", "name", "captures", "begin", "end", "beginCaptures", "endCaptures", "contentName",
    "patterns", "include", "comment",
}  # fmt: skip


@dataclass
class _Open:
    scopes: tuple[str, ...]
    patterns: list[dict[str, Any]]
    end: Any | None
    end_captures: dict[str, Any]
    outer: tuple[str, ...]  # the scopes outside this rule's contentName (for its end)


class Grammar:
    """A parsed grammar; :meth:`tokenize` gives every character's scopes."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data
        self.repository: dict[str, Any] = data.get("repository", {})
        self._regex: dict[str, Any] = {}
        self._check(data.get("patterns", []))
        for rule in self.repository.values():
            self._check([rule])

    def _check(self, rules: list[dict[str, Any]]) -> None:
        for rule in rules:
            unknown = set(rule) - _RULE_KEYS
            assert not unknown, f"rule keys this tokenizer does not implement: {unknown}"
            assert "\\1" not in rule.get("end", ""), "back-references in `end` are not implemented"
            self._check(rule.get("patterns", []))

    def regex(self, source: str) -> Any:
        if source not in self._regex:
            self._regex[source] = onigurumacffi.compile(source)
        return self._regex[source]

    def flatten(
        self, rules: list[dict[str, Any]], seen: frozenset[str] = frozenset()
    ) -> list[dict[str, Any]]:
        out: list[dict[str, Any]] = []
        for rule in rules:
            inc = rule.get("include")
            if inc is None:
                if "match" in rule or "begin" in rule:
                    out.append(rule)
                else:
                    out += self.flatten(rule.get("patterns", []), seen)
            elif inc == "$self":
                if inc not in seen:
                    out += self.flatten(self.data["patterns"], seen | {inc})
            else:
                assert inc.startswith("#"), f"unsupported include {inc!r}"
                if inc not in seen:
                    out += self.flatten([self.repository[inc[1:]]], seen | {inc})
        return out

    def tokenize(self, text: str) -> list[list[tuple[str, ...]]]:
        """``scopes[line][column]`` (0-based) for every character of ``text`` but the newlines."""
        root = (self.data["scopeName"],)
        stack = [_Open(root, self.flatten(self.data["patterns"]), None, {}, root)]
        out: list[list[tuple[str, ...]]] = []
        for line in text.split("\n"):
            s = line + "\n"
            row: list[tuple[str, ...]] = [root] * len(s)
            pos = 0
            while pos < len(s):
                top = stack[-1]
                best: tuple[int, int, Any, dict[str, Any] | None] | None = None
                if top.end is not None:
                    m = top.end.search(s, pos)
                    if m is not None:
                        best = (m.start(), -1, m, None)
                for k, rule in enumerate(top.patterns):
                    m = self.regex(rule.get("match") or rule["begin"]).search(s, pos)
                    if m is not None and (best is None or m.start() < best[0]):
                        best = (m.start(), k, m, rule)
                if best is None:
                    row[pos:] = [top.scopes] * (len(s) - pos)
                    break
                start, _, m, rule = best
                row[pos:start] = [top.scopes] * (start - pos)
                if rule is None:  # the open rule ends
                    self._paint(row, m, top.outer, top.end_captures)
                    stack.pop()
                    pos = m.end()
                    continue
                scopes = top.scopes + ((rule["name"],) if "name" in rule else ())
                if "match" in rule:
                    self._paint(row, m, scopes, rule.get("captures", {}))
                    if m.end() == m.start():  # an empty match: move on, as the engine does
                        row[m.start()] = top.scopes
                        pos = m.end() + 1
                        continue
                else:
                    self._paint(row, m, scopes, rule.get("beginCaptures", rule.get("captures", {})))
                    inner = scopes + ((rule["contentName"],) if "contentName" in rule else ())
                    end = self.regex(rule["end"])
                    stack.append(
                        _Open(
                            inner,
                            self.flatten(rule.get("patterns", [])),
                            end,
                            rule.get("endCaptures", rule.get("captures", {})),
                            scopes,
                        )
                    )
                pos = m.end()
            out.append(row[: len(line)])
        return out

    @staticmethod
    def _paint(row: list[tuple[str, ...]], m: Any, scopes: tuple[str, ...], captures: dict[str, Any]) -> None:
        row[m.start() : m.end()] = [scopes] * (m.end() - m.start())
        for group, capture in sorted(captures.items(), key=lambda kv: int(kv[0])):
            a, b = m.span(int(group))
            if a >= 0 and "name" in capture:
                for i in range(a, b):
                    row[i] = row[i] + (capture["name"],)
