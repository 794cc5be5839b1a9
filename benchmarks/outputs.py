"""Where a benchmark writes: a folder of the user's own by default, never over the
committed results.

``benchmarks/results/`` holds the reference results the README quotes and the tests check;
a rerun goes to ``benchmarks/results/local/`` (ignored by git) unless ``--out`` names the
committed file, which regenerates the reference on purpose.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["LOCAL", "RESULTS", "add_out_argument"]

#: The committed reference results (README figures, tests).
RESULTS = Path(__file__).resolve().parent / "results"
#: The default home of a rerun (git-ignored).
LOCAL = RESULTS / "local"


def add_out_argument(
    parser: argparse.ArgumentParser, name: str, flag: str = "--out", what: str = "result file"
) -> None:
    """Add ``flag`` (a path, default ``benchmarks/results/local/<name>``) to ``parser``; its
    help says how to regenerate the committed ``benchmarks/results/<name>`` instead."""
    parser.add_argument(
        flag,
        type=Path,
        default=LOCAL / name,
        help=f"{what} (default: benchmarks/results/local/{name}, beside the committed results; "
        f"{flag} benchmarks/results/{name} regenerates the reference the README quotes)",
    )
