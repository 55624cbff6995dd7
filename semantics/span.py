"""Source positions shared by every phase."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, order=True)
class Span:
    """A region of a source file; lines and columns are 1-based, ``end_column`` exclusive."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        if not self.located:
            return self.file
        return f"{self.file}:{self.line}:{self.column}"

    @property
    def located(self) -> bool:
        """Whether the span is a place in the file (not the file as a whole)."""
        return self.line > 0

    @staticmethod
    def whole_file(file: str) -> Span:
        """The file as a whole, with no place in it (a file that cannot be read): line 0."""
        return Span(file, 0, 0, 0, 0)

    @staticmethod
    def unknown(file: str = "<unknown>") -> Span:
        return Span(file, 1, 1, 1, 1)
