"""Rich tables for every subcommand's report, printed literally.

Rich reads ``[...]`` as markup, so a header such as ``U [m/s]`` lost its unit. Here
titles, headers and cells are escaped (:func:`rich.markup.escape`) unless a cell is built
with :func:`styled` (for deliberate markup such as a green PASS).
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = [
    "Styled",
    "add_row",
    "console",
    "fit",
    "new_table",
    "print_tables",
    "render_text",
    "styled",
]


class Styled(str):
    """A cell whose rich markup is meant (not escaped)."""


def styled(text: str) -> Styled:
    """Mark ``text`` as deliberate rich markup, e.g. ``styled("[green]PASS[/green]")``."""
    return Styled(text)


def _cell(value: Any) -> str:
    from rich.markup import escape

    if isinstance(value, Styled):
        return str(value)
    return escape(str(value))


def new_table(
    title: str, columns: Sequence[str], justify: str = "right", first_left: bool = False
) -> Any:
    """A ``rich.table.Table`` with the escaped ``title`` and ``columns``.

    Rows go in with ``table.add_row(*cells(...))`` or :func:`add_row`; the columns are
    right-justified (the first one left-justified with ``first_left``). A cell that cannot
    fit folds onto the next line (never an ellipsis: no text is lost).
    """
    from rich.table import Table

    table = Table(title=_cell(title))
    for i, col in enumerate(columns):
        table.add_column(
            _cell(col),
            justify="left" if (first_left and i == 0) else justify,
            overflow="fold",
        )
    return table


def add_row(table: Any, *cells: Any, end_section: bool = False) -> None:
    """Add a row of cells (escaped unless :func:`styled`) to a :func:`new_table` table."""
    table.add_row(*(_cell(c) for c in cells), end_section=end_section)


def console(width: int | None = None, file: Any = None) -> Any:
    """A ``rich.console.Console`` as wide as the terminal; where the output is not a
    terminal (a pipe or a file), ``width`` columns (None: rich's default, ``COLUMNS`` or 80).
    """
    from rich.console import Console

    out = Console(file=file)
    if width is not None and not out.is_terminal and "COLUMNS" not in os.environ:
        out = Console(file=file, width=width)
    return out


def _natural_width(out: Any, table: Any) -> int:
    from rich.measure import Measurement

    return Measurement.get(out, out.options.update(width=10_000), table).maximum


def _part(table: Any, columns: list[int], title: str | None) -> Any:
    from rich.table import Table

    part = Table(title=title, title_justify=table.title_justify)
    for i in columns:
        c = table.columns[i]
        part.add_column(c.header, justify=c.justify, overflow=c.overflow, no_wrap=c.no_wrap)
    cells = [list(table.columns[i].cells) for i in columns]
    for r, row in enumerate(table.rows):
        part.add_row(*(col[r] for col in cells), end_section=row.end_section)
    return part


def fit(table: Any, width: int, out: Any = None) -> list[Any]:
    """``table`` as one or more tables that each fit ``width`` columns.

    A table wider than ``width`` is split into parts by columns, each repeating the first
    column (the row's name) and titled "(part k of m)", so that a row of a wide
    report stays one line per part in a narrow terminal instead of every cell wrapping
    into the next; a column too wide even alone folds its text (no cell is cut).
    """
    from rich.console import Console

    out = out or Console(file=io.StringIO(), width=width)
    n = len(table.columns)
    if n <= 2 or _natural_width(out, table) <= width:
        return [table]
    groups: list[list[int]] = []
    group = [0]
    for i in range(1, n):
        if len(group) > 1 and _natural_width(out, _part(table, group + [i], None)) > width:
            groups.append(group)
            group = [0]
        group.append(i)
    groups.append(group)
    if len(groups) == 1:
        return [table]
    title = str(table.title or "")
    parts = []
    for k, g in enumerate(groups, 1):
        span = f"(part {k} of {len(groups)})"
        parts.append(_part(table, g, f"{title} {span}" if title else span))
    return parts


def print_tables(tables: Iterable[Any], pipe_width: int | None = None, file: Any = None) -> None:
    """Print ``tables`` so that they fit the terminal (:func:`fit`); where the output is not
    a terminal, ``pipe_width`` columns (e.g. a log keeps a report's natural width)."""
    out = console(pipe_width, file)
    for t in tables:
        for part in fit(t, out.width, out):
            out.print(part)


def render_text(table: Any, width: int = 200) -> str:
    """The plain text a table prints as in a terminal ``width`` columns wide (split by
    :func:`fit` as :func:`print_tables` does), for tests and logs."""
    from rich.console import Console

    buf = io.StringIO()
    out = Console(file=buf, width=width, color_system=None, legacy_windows=False)
    for part in fit(table, width, out):
        out.print(part)
    return buf.getvalue()
