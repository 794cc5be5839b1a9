"""The help formatting every ``swimenv`` subcommand uses.

One formatter: descriptions keep their line breaks (reST ``literals`` and ``:role:`x```
shown as plain text), and each option shows its default once, as ``(default: X)``,
unless its help already says what the default is or there is none to show.
"""

from __future__ import annotations

import argparse
import re

__all__ = ["HelpFormatter", "add_bem_numerics", "add_subcommand", "plain"]

_ROLE = re.compile(r":[a-z]+:`~?([^`]+)`")
#: Help text that already states its default: "(default ...", "default: ...", "%(default)s".
_SAYS_DEFAULT = re.compile(r"\(default|default:|%\(default\)", re.IGNORECASE)


def plain(text: str | None) -> str | None:
    """``text`` with reST markup removed: ````x```` and ``:func:`x``` become ``x``."""
    if text is None:
        return None
    return _ROLE.sub(r"\1", text).replace("``", "")


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Raw descriptions, plain text, and each option's default shown exactly once."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = plain(action.help) or ""
        if "%(" not in text:
            text = text.replace("%", "%%")
        default = action.default
        if (
            _SAYS_DEFAULT.search(text)
            or default is None
            or default is argparse.SUPPRESS
            or isinstance(default, bool)
            or action.nargs == 0
            or not action.option_strings
            and action.nargs in (argparse.OPTIONAL, argparse.ZERO_OR_MORE)
            and not default
        ):
            return text
        shown = " ".join(map(str, default)) if isinstance(default, list | tuple) else default
        shown = str(shown).replace("%", "%%")
        return f"{text} (default: {shown})".strip()


def add_subcommand(
    subparsers: argparse._SubParsersAction, name: str, help: str, doc: str | None = None
) -> argparse.ArgumentParser:
    """Add subcommand ``name`` with the shared :class:`HelpFormatter`.

    ``help`` is its one-line summary in ``swimenv --help``; ``doc`` (a module docstring)
    becomes its description, reST markup shown as plain text.
    """
    return subparsers.add_parser(
        name, help=help, description=plain(doc.strip()) if doc else help,
        formatter_class=HelpFormatter,
    )  # fmt: skip


def add_bem_numerics(p: argparse.ArgumentParser) -> None:
    """``--resolution`` (default the ``rl`` preset) and ``--steps-per-cycle`` (default the
    resolution's own), the BEM numerics of every subcommand that runs the panel method."""
    p.add_argument(
        "--resolution",
        default="rl",
        help="BEM numerics: rl (two extrapolated levels), or the mesh presets coarse, paper",
    )
    p.add_argument(
        "--steps-per-cycle",
        type=int,
        default=None,
        help="BEM time steps per cycle (default: the resolution's own: rl 20, coarse 30, paper 50)",
    )
