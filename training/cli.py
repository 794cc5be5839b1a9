"""The ``swimenv`` command line.

Each subcommand lives in its own module under ``training/`` that defines
``register(subparsers)``: it adds its parser and sets ``func`` to a callable taking the
parsed arguments and returning an exit code. Add a module to :data:`SUBCOMMANDS` to add a
subcommand.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys

import yaml

from training.common.io import OUTPUT_ERRNOS, OutputPathError

#: Modules that provide subcommands, in the order ``--help`` lists them.
SUBCOMMANDS = [
    "training.assess.demo",
    "training.learning.learn",
    "training.learning.train",
    "training.assess.evaluate",
    "training.study.sweep",
    "training.study.fit",
    "training.study.fit_wake",
    "training.study.fit_gait",
    "training.study.compare",
    "training.study.gait_search_run",
    "training.transfer",
    "training.precompile",
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``swimenv`` command."""
    parser = argparse.ArgumentParser(
        prog="swimenv", description="Self-propelled pitching-wing environments and tools."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


#: The failures a user can cause with a bad argument or a bad file: reported in one line.
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,  # also json.JSONDecodeError and UnicodeDecodeError
    FileNotFoundError,
    NotADirectoryError,
    IsADirectoryError,
    PermissionError,
    OutputPathError,  # an output path that cannot take the results (one line already)
    KeyError,
    yaml.YAMLError,
    json.JSONDecodeError,
)


def error_line(exc: BaseException) -> str:
    """The one-line message of an expected failure: ``str(exc)`` (a KeyError's key named as
    a missing entry), its newlines folded, its type added where the text alone is empty."""
    if isinstance(exc, KeyError):
        text = f"missing entry {exc.args[0]!r}" if exc.args else "missing entry"
    elif isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.strerror}: {exc.filename}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


#: The arguments that name where a command writes, in the order they take precedence.
_OUTPUT_ARGS = ("resume", "out", "runs")


def run_command(prog: str, func, args: argparse.Namespace) -> int:
    """``func(args)`` as an exit code; an expected failure (:data:`EXPECTED_ERRORS`: bad
    arguments, missing files, bad config/JSON/YAML, an output path that cannot be written,
    and any OSError of a full, read-only or size-limited destination) becomes one line
    ``<prog>: error: ...`` on stderr and exit status 2. Anything else is a bug and keeps
    its traceback."""
    try:
        return int(func(args) or 0)
    except EXPECTED_ERRORS as exc:
        print(f"{prog}: error: {error_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full or read-only disk met while writing: not a bug
        if exc.errno not in OUTPUT_ERRNOS:
            raise
        line = error_line(exc)
        if exc.filename is None:  # a library's writer (TensorBoard, a log) named no file
            where = next((getattr(args, k) for k in _OUTPUT_ARGS if getattr(args, k, None)), None)
            if where is not None:
                line += f" (while writing under {where})"
        print(f"{prog}: error: {line}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``swimenv`` console script; expected failures of a subcommand
    are one line ``swimenv <cmd>: error: ...`` and exit status 2 (:func:`run_command`)."""
    args = build_parser().parse_args(argv)
    return run_command(f"swimenv {args.command}", args.func, args)


if __name__ == "__main__":
    sys.exit(main())
