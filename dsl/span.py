"""Source positions: 1-based line and column, exclusive end column."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class Span:
    line: int
    column: int
    end_line: int
    end_column: int
    file: str = "<input>"

    def to_json(self) -> dict:
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }

    @classmethod
    def from_json(cls, data: dict) -> Span:
        return cls(
            line=int(data["line"]),
            column=int(data["column"]),
            end_line=int(data.get("end_line", data["line"])),
            end_column=int(data.get("end_column", data["column"] + 1)),
            file=str(data.get("file", "<input>")),
        )

    def join(self, other: Span) -> Span:
        """The smallest span covering both."""
        start = min((self.line, self.column), (other.line, other.column))
        end = max((self.end_line, self.end_column), (other.end_line, other.end_column))
        return Span(start[0], start[1], end[0], end[1], self.file)


NO_SPAN = Span(1, 1, 1, 1, "<none>")
