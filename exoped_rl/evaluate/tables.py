"""The one writer of the tables in reports and on the terminal: markdown and aligned text.

Every table is a header and rows of cells already formatted as text; the callers decide
the numbers' formats, these functions only lay the cells out.
"""

from __future__ import annotations

from collections.abc import Sequence


def markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A markdown table: the header, the ``|---|`` rule, a line per row."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(row) + " |" for row in rows])


def aligned(header: Sequence[str], rows: Sequence[Sequence[str]], left_columns: int = 0) -> str:
    """A plain-text table for the terminal: columns padded to their widest cell, the header
    left-aligned, the cells right-aligned except the first ``left_columns``."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    for row in rows:
        cells = zip(row, widths, strict=True)
        lines.append(
            "  ".join(
                c.ljust(w) if i < left_columns else c.rjust(w) for i, (c, w) in enumerate(cells)
            )
        )
    return "\n".join(lines)
