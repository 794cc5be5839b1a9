"""The help formatting every ``swimenv`` subcommand uses.

One formatter: descriptions keep their line breaks (reST ``literals`` and ``:role:`x```
shown as plain text), and each option shows its default once, as ``(default: X)``,
unless its help already says what the default is or there is none to show.
"""

from __future__ import annotations

import argparse
import math
import os
import re
from collections.abc import Callable

from solver.panel.presets import (
    DEFAULT_RESOLUTION,
    EXTRAPOLATED_LEVELS,
    MESH_PRESETS,
    PRESET_NAMES,
    table_steps,
)

__all__ = [
    "BEM_RESOLUTIONS",
    "MAX_BEM_STEPS",
    "MAX_CYCLES",
    "MAX_TIMESTEPS",
    "MIN_BEM_STEPS",
    "HelpFormatter",
    "add_bem_numerics",
    "add_subcommand",
    "check_bem_numerics",
    "float_arg",
    "int_arg",
    "max_threads",
    "output_dir_arg",
    "plain",
    "positive_int",
    "seed_arg",
    "threads_arg",
    "timesteps_arg",
]

#: Largest training budget any option accepts: 10^10 env steps is days of training on the
#: batched surrogate and years on the BEM; larger is a typo (``-n 1e15``).
MAX_TIMESTEPS = 10**10
#: Largest cycle count of an episode or a cruise search (the env's target horizon limit).
MAX_CYCLES = 10_000
#: BEM time steps per cycle: the env's minimum, and a maximum far beyond the paper's 50.
MIN_BEM_STEPS, MAX_BEM_STEPS = 8, 2000
#: The ``--resolution`` presets: the extrapolated pair ``rl`` and the mesh presets (the one
#: table, :mod:`solver.panel.presets`).
BEM_RESOLUTIONS = PRESET_NAMES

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
        default=DEFAULT_RESOLUTION,
        choices=BEM_RESOLUTIONS,
        help=f"BEM numerics: {', '.join(EXTRAPOLATED_LEVELS)} (two extrapolated levels), or "
        f"the mesh presets {', '.join(MESH_PRESETS)}",
    )
    p.add_argument(
        "--steps-per-cycle",
        type=int_arg(MIN_BEM_STEPS, MAX_BEM_STEPS),
        default=None,
        help="BEM time steps per cycle (default: the resolution's own: "
        + ", ".join(f"{name} {table_steps(name)}" for name in BEM_RESOLUTIONS)
        + ")",
    )


# ------------------------------------------------------------------------- number options
def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e16 else f"{x:g}"


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"{'(' if lo_open else '['}{_num(lo)}, {_num(hi)}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_num(lo)}"
    return f"{'<' if hi_open else '<='} {_num(hi)}"


def int_arg(lo: int | None = None, hi: int | None = None, note: str = "") -> Callable[[str], int]:
    """An argparse ``type`` for an integer in ``[lo, hi]`` (None: unbounded on that side).

    ``"1e6"`` is read as 1000000 (an integral float is an integer); anything else that is
    not an integer, or lies outside the range, is a parse error naming the range (and
    ``note``, the reason for the bound, where given).
    """
    where = _interval(lo, hi, False, False) if lo is not None or hi is not None else ""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            try:
                number = float(text)
            except ValueError:
                number = math.nan
            if not (math.isfinite(number) and number.is_integer()):
                raise argparse.ArgumentTypeError(
                    f"must be an integer{' in ' + where if where else ''}, got {text!r}"
                ) from None
            value = int(number)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            why = f" ({note})" if note else ""
            raise argparse.ArgumentTypeError(f"must be an integer in {where}{why}, got {text!r}")
        return value

    parse.__name__ = "integer"
    return parse


def float_arg(
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    note: str = "",
) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number in the interval from ``lo`` to ``hi``
    (closed ends unless ``lo_open``/``hi_open``; None: unbounded on that side). NaN, inf,
    non-numbers and values outside are parse errors naming the interval (and ``note``)."""
    where = _interval(lo, hi, lo_open, hi_open) if lo is not None or hi is not None else ""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        bad = not math.isfinite(value)
        if not bad and lo is not None:
            bad = value <= lo if lo_open else value < lo
        if not bad and hi is not None:
            bad = value >= hi if hi_open else value > hi
        if bad:
            what = f"a finite number{' in ' + where if where else ''}"
            why = f" ({note})" if note else ""
            raise argparse.ArgumentTypeError(f"must be {what}{why}, got {text!r}")
        return value

    parse.__name__ = "number"
    return parse


#: A count that must be at least 1 (cycles, targets, workers, episodes ...).
positive_int = int_arg(1)
#: A seed: NumPy's and Gymnasium's seeds are non-negative and fit 32 bits.
seed_arg = int_arg(0, 2**32 - 1, "seeds are non-negative 32-bit integers")
#: A training budget in env steps (``1e5`` accepted).
timesteps_arg = int_arg(1, MAX_TIMESTEPS, "more is days of training on the surrogate")


def threads_arg(text: str) -> int:
    """An argparse ``type`` for a thread or worker count: 1 to :func:`max_threads` (more
    only wait for each other on this machine's cores, and 10^5 threads crash the
    process)."""
    cores = os.cpu_count() or 1
    return int_arg(1, max_threads(), f"this machine has {cores} cores")(text)


def max_threads() -> int:
    """The largest thread or worker count an option accepts: the cores, or 8 on a
    smaller machine (a small oversubscription is harmless, and a command line written on
    one machine keeps working on a smaller one)."""
    return max(os.cpu_count() or 1, 8)


threads_arg.__name__ = "integer"


def output_dir_arg(text: str) -> str:
    """An argparse ``type`` for an output folder: the text unchanged unless it names a file
    or a symbolic link to nothing (a parse error saying so). Whether the folder can be
    created and written is checked when the command starts
    (:func:`training.common.io.prepare_output_dir`), before its work."""
    from pathlib import Path

    path = Path(text)
    if not text:
        raise argparse.ArgumentTypeError("must be a folder path, got ''")
    if path.is_symlink() and not path.exists():
        raise argparse.ArgumentTypeError(f"{text} is a symbolic link to nothing, not a folder")
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file, not a folder")
    return text


output_dir_arg.__name__ = "folder"


def check_bem_numerics(resolution: str, steps_per_cycle: int | None) -> None:
    """ValueError unless ``steps_per_cycle`` suits ``resolution`` (an extrapolated preset
    such as ``rl`` runs only its own validated steps): checked before a subcommand starts
    its work, where argparse alone cannot see the pair."""
    from solver.bem import preset_steps

    preset_steps(resolution, steps_per_cycle)
