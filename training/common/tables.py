"""Rich tables for every subcommand's report, printed literally.

Rich reads ``[...]`` as markup, so a header such as ``U [m/s]`` lost its unit. Here
titles, headers and cells are escaped (:func:`rich.markup.escape`) unless a cell is built
with :func:`styled` (for deliberate markup such as a green PASS).
"""

from __future__ import annotations

import io
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ["Styled", "add_row", "console", "new_table", "print_tables", "render_text", "styled"]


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
    right-justified (the first one left-justified with ``first_left``).
    """
    from rich.table import Table

    table = Table(title=_cell(title))
    for i, col in enumerate(columns):
        table.add_column(_cell(col), justify="left" if (first_left and i == 0) else justify)
    return table


def add_row(table: Any, *cells: Any, end_section: bool = False) -> None:
    """Add a row of cells (escaped unless :func:`styled`) to a :func:`new_table` table."""
    table.add_row(*(_cell(c) for c in cells), end_section=end_section)


def console(min_width: int = 120, file: Any = None) -> Any:
    """A ``rich.console.Console`` at least ``min_width`` columns wide."""
    from rich.console import Console

    return Console(width=max(Console().width, min_width), file=file)


def print_tables(tables: Iterable[Any], min_width: int = 120) -> None:
    """Print ``tables`` to the terminal on one console at least ``min_width`` wide."""
    out = console(min_width)
    for t in tables:
        out.print(t)


def render_text(table: Any, width: int = 200) -> str:
    """The plain text a table prints as (for tests and logs), ``width`` columns wide."""
    from rich.console import Console

    buf = io.StringIO()
    Console(file=buf, width=width, color_system=None, legacy_windows=False).print(table)
    return buf.getvalue()
