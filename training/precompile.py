"""``swimenv compile``: compile the numba kernels now rather than at their first use.

A fresh install compiles each kernel the first time it runs (a one-line notice counts the
seconds; numba's cache keeps it afterwards). This command compiles the env's step kernels
(single env, vector env serial and threaded), the surrogate's batch kernels and the panel
method's kernels with one progress bar, so that the first result of every snippet comes
at once. On a warm cache it takes about a second.
"""

from __future__ import annotations

import argparse

from swimenv.compile import compile_kernels
from training.common.cli import add_subcommand


def _main(args: argparse.Namespace) -> int:
    timings = compile_kernels(bem=not args.no_bem, progress=not args.quiet)
    total = sum(seconds for _, seconds in timings)
    if not args.quiet:
        for name, seconds in timings:
            print(f"{name}: {seconds:.1f} s")
        print(f"compiled (or loaded from the cache) in {total:.1f} s")
    return 0


def register(subparsers) -> None:
    """Add the ``compile`` subcommand to the ``swimenv`` CLI."""
    cmd = add_subcommand(
        subparsers, "compile", "compile the numba kernels now (fresh install), with progress",
        __doc__,
    )  # fmt: skip
    cmd.add_argument("--no-bem", action="store_true", help="skip the panel method's kernels")
    cmd.add_argument("--quiet", action="store_true", help="no progress bar and no timings")
    cmd.set_defaults(func=_main)
