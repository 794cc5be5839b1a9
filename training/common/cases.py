"""The case files of a sweep (``<out>/cases/<key>.json``): their one schema and their reader.

Every reader of case files (the sweep's resume, ``swimenv fit``, the study tests) goes
through :func:`read_case`, which checks a file against :func:`validate_record`: a JSON
object whose ``key`` names the file and agrees with its inputs, a known ``status``
(``"ok"`` or ``"failed"``) and ``solver``, positive finite inputs, and, for a case at
cruise, finite numbers for every result (positive speed, a whole number of cycles). A file
that fails raises :class:`CaseFileError` naming the file and what is wrong; the sweep
reruns such a case, the fit skips it and says so.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "FIELDS",
    "INPUTS",
    "RESULTS",
    "SOLVERS",
    "CaseFileError",
    "case_key",
    "read_case",
    "scan_cases",
    "validate_record",
]

#: Fields of a record, in the column order of results.csv.
FIELDS = (
    "key", "status", "solver", "resolution", "steps_per_cycle",
    "aspect_ratio", "amplitude", "frequency", "lighthill", "mass_ratio",
    "speed", "k", "St", "C_T", "C_P", "C_T_dyn", "C_P_dyn", "efficiency", "C_T_net",
    "thrust", "drag", "power", "cycles", "wall_time", "error",
)  # fmt: skip
#: The inputs of a case (positive finite numbers).
INPUTS = ("aspect_ratio", "amplitude", "frequency", "lighthill", "mass_ratio")
#: The results a case at cruise must have as finite numbers.
RESULTS = ("speed", "k", "St", "C_T", "C_P", "C_T_dyn", "C_P_dyn", "efficiency", "C_T_net",
           "thrust", "drag", "power")  # fmt: skip
#: The solvers (backends) a record may name.
SOLVERS = ("bem", "surrogate")


class CaseFileError(ValueError):
    """A case file that is not a valid record; the message names the file."""


def case_key(
    aspect_ratio: float, amplitude: float, frequency: float, lighthill: float, mass_ratio: float
) -> str:
    """The file-name-safe identifier of a case, e.g. ``AR2_A0.4_f1_Li0.1_m1``."""
    return f"AR{aspect_ratio:g}_A{amplitude:g}_f{frequency:g}_Li{lighthill:g}_m{mass_ratio:g}"


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _problems(rec: Any, stem: str | None) -> list[str]:
    if not isinstance(rec, Mapping):
        return [f"holds a JSON {type(rec).__name__}, not an object (a record)"]
    out = [f"no {name!r}" for name in FIELDS if name not in rec and name != "error"]
    if out:
        return out
    if rec["status"] not in ("ok", "failed"):
        out.append(f"status {rec['status']!r} is neither 'ok' nor 'failed'")
    if rec["solver"] not in SOLVERS:
        out.append(f"solver {rec['solver']!r} is not one of {SOLVERS}")
    if not isinstance(rec["resolution"], str):
        out.append(f"resolution {rec['resolution']!r} is not a name")
    steps = rec["steps_per_cycle"]
    if not (isinstance(steps, int) and not isinstance(steps, bool) and steps >= 0):
        out.append(f"steps_per_cycle {steps!r} is not a count")
    bad_inputs = [n for n in INPUTS if not (_number(rec[n]) and rec[n] > 0)]
    out += [f"{n} {rec[n]!r} is not a positive finite number" for n in bad_inputs]
    if not bad_inputs:
        key = case_key(*(float(rec[n]) for n in INPUTS))
        if rec["key"] != key:
            out.append(f"key {rec['key']!r} does not match its inputs ({key})")
    if stem is not None and rec["key"] != stem:
        out.append(f"key {rec['key']!r} is not the file's name")
    if rec["wall_time"] is not None and not (_number(rec["wall_time"]) and rec["wall_time"] >= 0):
        out.append(f"wall_time {rec['wall_time']!r} is not a duration")
    if "tol" in rec and not (_number(rec["tol"]) and rec["tol"] > 0):
        out.append(f"tol {rec['tol']!r} is not a positive number")
    if rec["status"] == "ok":
        out += [f"{n} {rec[n]!r} is not a finite number" for n in RESULTS if not _number(rec[n])]
        if _number(rec["speed"]) and rec["speed"] <= 0:
            out.append(f"speed {rec['speed']!r} is not positive")
        cycles = rec["cycles"]
        if not (isinstance(cycles, int) and not isinstance(cycles, bool) and cycles >= 1):
            out.append(f"cycles {cycles!r} is not a positive count")
    elif rec["status"] == "failed" and not isinstance(rec.get("error"), str):
        out.append("a failed case without its error message")
    return out


def validate_record(rec: Any, name: str | Path | None = None) -> dict[str, Any]:
    """``rec`` (a decoded case file) as a dict when it is a valid record, else raise
    :class:`CaseFileError` listing what is wrong, prefixed by ``name`` (the file). With
    ``name`` a path, the record's ``key`` must also be the file's name (its stem)."""
    stem = Path(name).stem if isinstance(name, Path) else None
    problems = _problems(rec, stem)
    if problems:
        prefix = f"{name}: " if name is not None else ""
        shown = "; ".join(problems[:4]) + ("; ..." if len(problems) > 4 else "")
        raise CaseFileError(f"{prefix}not a valid case record: {shown}")
    return dict(rec)


def read_case(path: str | Path) -> dict[str, Any]:
    """The record in the case file ``path``, checked by :func:`validate_record`; an
    unreadable file, bytes that are not UTF-8 JSON, or a bad record raise
    :class:`CaseFileError` naming the file."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
        rec = json.loads(text)
    except OSError as exc:
        raise CaseFileError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise CaseFileError(f"{path}: not a text (JSON) file") from None
    except json.JSONDecodeError as exc:
        raise CaseFileError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    return validate_record(rec, path)


def scan_cases(folder: str | Path) -> tuple[list[dict[str, Any]], list[tuple[Path, str]]]:
    """(valid records, bad files) of the case files ``<folder>/cases/*.json``, by file name:
    each bad file as (path, the :class:`CaseFileError` message)."""
    records, bad = [], []
    for path in sorted((Path(folder) / "cases").glob("*.json")):
        try:
            records.append(read_case(path))
        except CaseFileError as exc:
            bad.append((path, str(exc)))
    return records, bad
