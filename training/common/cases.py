"""The case files of a sweep (``<out>/cases/<key>.json``): their one schema and their reader.

Every reader of case files (the sweep's resume, ``swimenv fit``, the study tests) goes
through :func:`read_case`, which checks a file against :func:`validate_record`: a JSON
object whose ``key`` names the file and agrees with its inputs, a known ``status``
(``"ok"`` or ``"failed"``) and ``solver``, positive finite inputs, and, for a case at
cruise, finite numbers for every result (positive speed, a whole number of cycles). A file
that fails raises :class:`CaseFileError` naming the file and what is wrong; the sweep
reruns such a case, the fit skips it and says so.

The transfer study's cache records (``<out>/cache/cruise_*.json``, ``episode_*.json``) are
checked the same way by :func:`read_cache_record`: a record that is not valid for its kind
(:func:`cruise_record_problems`, :func:`episode_record_problems`) is ignored with a
:class:`CacheRecordWarning` naming the file and what is wrong, and its work is redone.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = [
    "FIELDS",
    "INPUTS",
    "RESULTS",
    "SOLVERS",
    "CacheRecordWarning",
    "CaseFileError",
    "case_key",
    "cruise_record_problems",
    "episode_record",
    "episode_record_problems",
    "read_cache_record",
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


# -- the transfer study's cache records ---------------------------------------------------
class CacheRecordWarning(UserWarning):
    """A cache record that is not valid for its kind was ignored (its work is redone)."""


#: Numbers of a cruise record at cruise ("ok"): finite, and positive where marked.
CRUISE_NUMBERS = {"amplitude": True, "frequency": True, "speed": True, "power": True,
                  "k": True, "power_constant": True, "thrust": False, "drag": False,
                  "efficiency": False, "C_T_net": False}  # fmt: skip
#: Settled means an episode record must have (numbers; NaN is stored as null).
EPISODE_SETTLED = ("speed", "power", "frequency", "amplitude", "predicted_speed",
                   "predicted_power")  # fmt: skip


def _count(value: Any, lo: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= lo


def _common_problems(rec: Any) -> list[str]:
    if not isinstance(rec, Mapping):
        return [f"holds a JSON {type(rec).__name__}, not an object (a record)"]
    out = []
    if not isinstance(rec.get("inputs"), Mapping):
        out.append("no 'inputs' object")
    wall = rec.get("wall_time_s")
    if not (_number(wall) and wall >= 0):
        out.append(f"wall_time_s {wall!r} is not a duration")
    return out


def cruise_record_problems(rec: Any) -> list[str]:
    """What is wrong with a transfer cruise record (``training.transfer.study.bem_cruise``):
    a status ``"ok"`` record needs its cruise numbers finite (speed, power, k and P/U^3
    positive), ``converged`` a bool, ``cycles`` a positive count and ``stats`` an object; a
    ``"failed"`` one its error message. Empty when it is valid."""
    out = _common_problems(rec)
    if not isinstance(rec, Mapping):
        return out
    status = rec.get("status")
    for name in ("amplitude", "frequency"):
        if not (_number(rec.get(name)) and rec[name] > 0):
            out.append(f"{name} {rec.get(name)!r} is not a positive finite number")
    if status == "ok":
        for name, positive in CRUISE_NUMBERS.items():
            v = rec.get(name)
            if not (_number(v) and (v > 0 or not positive)):
                kind = "positive finite" if positive else "finite"
                out.append(f"{name} {v!r} is not a {kind} number")
        if not isinstance(rec.get("converged"), bool):
            out.append(f"converged {rec.get('converged')!r} is not true or false")
        if not _count(rec.get("cycles"), 1):
            out.append(f"cycles {rec.get('cycles')!r} is not a positive count")
        if not isinstance(rec.get("stats"), Mapping):
            out.append("no 'stats' object")
        first = rec.get("first_cruise", {})
        if not (isinstance(first, Mapping) and all(_number(v) for v in first.values())):
            out.append(f"first_cruise {first!r} is not an object of numbers")
    elif status == "failed":
        if not isinstance(rec.get("error"), str):
            out.append("a failed cruise without its error message")
    else:
        out.append(f"status {status!r} is neither 'ok' nor 'failed'")
    return out


def _number_or_null(value: Any) -> bool:
    return value is None or _number(value)


def episode_record(
    inputs: Mapping[str, Any], target: float, episode: Any, settle: int, wall_time_s: float
) -> dict[str, Any]:
    """The cached record of one policy episode at ``target`` [m/s] (the shape that
    :func:`episode_record_problems` checks): its ``inputs``, the traces of ``episode`` (a
    ``training.common.episode`` result) as lists, their means over the last ``settle``
    cycles, the settled speed error, the failure (or None) and the wall time [s]."""
    from training.common.metrics import settled_means, speed_error

    rows = {k: v.tolist() for k, v in episode.traces.items()}
    settled = settled_means(rows, settle)
    return {
        "inputs": inputs,
        "target": float(target),
        "traces": rows,
        "settled": settled,
        "speed_error": speed_error(settled["speed"], target),
        "failure": episode.failure,
        "wall_time_s": wall_time_s,
    }


def episode_record_problems(rec: Any) -> list[str]:
    """What is wrong with a transfer episode record (``training.transfer.policy``): a
    positive ``target``, ``traces`` of equally long non-empty lists of numbers (or null)
    with speed, frequency and amplitude among them, ``settled`` means, a numeric
    ``speed_error`` (or null) and ``failure`` null or a message. Empty when it is valid."""
    out = _common_problems(rec)
    if not isinstance(rec, Mapping):
        return out
    if not (_number(rec.get("target")) and rec["target"] > 0):
        out.append(f"target {rec.get('target')!r} is not a positive finite number")
    traces = rec.get("traces")
    if not isinstance(traces, Mapping):
        out.append("no 'traces' object")
    else:
        lists = [v for v in traces.values() if isinstance(v, list)]
        if len(lists) != len(traces) or not all(all(_number_or_null(x) for x in v) for v in lists):
            out.append("traces are not lists of numbers")
        elif len({len(v) for v in lists}) != 1 or not lists[0]:
            out.append("traces are empty or of different lengths")
        missing = [k for k in ("speed", "frequency", "amplitude") if k not in traces]
        out += [f"no {k!r} trace" for k in missing]
    settled = rec.get("settled")
    if not isinstance(settled, Mapping):
        out.append("no 'settled' object")
    else:
        out += [
            f"settled {k} {settled.get(k)!r} is not a number"
            for k in EPISODE_SETTLED
            if not (k in settled and _number_or_null(settled[k]))
        ]
    if not _number_or_null(rec.get("speed_error", "missing")):
        out.append(f"speed_error {rec.get('speed_error')!r} is not a number")
    if not (rec.get("failure") is None or isinstance(rec.get("failure"), str)):
        out.append(f"failure {rec.get('failure')!r} is neither null nor a message")
    return out


def read_cache_record(
    path: str | Path, inputs: Any, problems: Callable[[Any], list[str]]
) -> dict[str, Any] | None:
    """The cache record at ``path`` when it exists, was made for ``inputs`` (already in
    their JSON form) and ``problems`` finds nothing wrong; else None, with a
    :class:`CacheRecordWarning` naming the file and the fault when the file exists but is
    unreadable or invalid (a record of other inputs is a different cache entry: silent)."""
    path = Path(path)
    try:
        rec = json.loads(path.read_bytes().decode("utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        _ignored(path, [f"unreadable ({type(exc).__name__})"])
        return None
    if isinstance(rec, Mapping) and rec.get("inputs") != inputs:
        return None
    found = problems(rec)
    if found:
        _ignored(path, found)
        return None
    return dict(rec)


def _ignored(path: Path, problems: list[str]) -> None:
    shown = "; ".join(problems[:4]) + ("; ..." if len(problems) > 4 else "")
    warnings.warn(
        f"cache record {path} ignored and recomputed: {shown}", CacheRecordWarning, stacklevel=3
    )
