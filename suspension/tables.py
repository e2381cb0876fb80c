"""Tables as people read them: aligned text, Markdown and CSV, from one description.

A :class:`Table` is a header row and rows of already formatted cells; every
table the toolkit prints or writes goes through it.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from suspension.output_files import whole_file


@dataclass
class Table:
    """Headers and rows of cells (strings), rendered three ways."""

    headers: Sequence[str]
    rows: list[Sequence[str]] = field(default_factory=list)
    #: right-align every column but the first in text output
    align_first_left: bool = False

    def add(self, cells: Sequence[object]) -> None:
        """Append a row; cells are turned into strings."""
        if len(cells) != len(self.headers):
            raise ValueError(f"a row needs {len(self.headers)} cells, got {len(cells)}")
        self.rows.append([str(c) for c in cells])

    def text(self) -> str:
        """Aligned plain text with a rule under the headers."""
        widths = [
            max([len(h), *(len(r[i]) for r in self.rows)]) for i, h in enumerate(self.headers)
        ]

        def line(cells):
            out = []
            for i, (c, w) in enumerate(zip(cells, widths)):
                out.append(c.ljust(w) if (i == 0 and self.align_first_left) else c.rjust(w))
            return "  ".join(out).rstrip()

        return "\n".join(
            [line(self.headers), line(["-" * w for w in widths])] + [line(r) for r in self.rows]
        )

    def __str__(self) -> str:
        return self.text()

    def markdown(self) -> str:
        """A GitHub-flavoured Markdown table."""
        lines = ["| " + " | ".join(self.headers) + " |", "|" + "---|" * len(self.headers)]
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        return "\n".join(lines)

    def csv(self) -> str:
        """CSV text with a header row."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(self.headers)
        writer.writerows(self.rows)
        return buf.getvalue()


def write_records_csv(records: list[dict], path: str | Path) -> Path:
    """Write dicts as CSV, one column per key seen in any record (in first-seen order)."""
    path = Path(path)
    fields = list(dict.fromkeys(k for r in records for k in r))
    with whole_file(path) as partial, partial.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(records)
    return path
