"""Plain-text tables of aligned columns, for the terminal, a pipe or a log file alike.

Every column is as wide as its widest cell: ids, material names and grid values are data of any length,
so no width is fixed in advance.
"""

from __future__ import annotations

from collections.abc import Sequence


def columns(header: Sequence[str], rows: Sequence[Sequence[str]], align: str, *, gap: int = 2) -> list[str]:
    """Lines of a table: column k is as wide as its widest cell, left (`l`) or right (`r`) aligned.

    The last column is not padded on the right, so free text (a skip reason) can end a row.
    """
    if len(align) != len(header) or any(len(r) != len(header) for r in rows):
        raise ValueError("every row needs one cell per column, and one alignment per column")
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows, strict=True)]
    sep = " " * gap

    def line(cells: Sequence[str]) -> str:
        out = [f"{c:<{w}}" if a == "l" else f"{c:>{w}}" for c, w, a in zip(cells, widths, align, strict=True)]
        return sep.join(out).rstrip()

    return [line(header), *(line(r) for r in rows)]
