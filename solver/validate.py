"""Input checks written once: "a finite number", "positive", "in a range", "an integer".

Every public constructor of the project validates its keywords through these helpers, so
bad input always fails the same way: a ``ValueError`` that names the argument, states the
allowed set and shows the value given. None of them accepts NaN or infinity.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

__all__ = [
    "finite",
    "integer",
    "is_real",
    "interval",
    "non_negative",
    "one_of",
    "optional",
    "positive",
    "in_range",
]


def is_real(value: Any) -> bool:
    """True for a real number: int, float, a numpy integer/floating scalar or 0-d array.

    Strings (``"1.5"``), bools (``True`` is not a number of cycles), complex numbers and
    containers are not real numbers, even where ``float()`` would convert them.
    """
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and (
            np.issubdtype(value.dtype, np.integer) or np.issubdtype(value.dtype, np.floating)
        )
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def finite(name: str, value: Any) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is a finite real number.

    Only real numbers count (:func:`is_real`): ``"1.5"``, ``True`` and ``1 + 0j`` are refused.
    """
    if not is_real(value):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def positive(name: str, value: Any) -> float:
    """``value`` as a float; ValueError unless it is finite and > 0."""
    v = finite(name, value)
    if not v > 0:
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


def non_negative(name: str, value: Any) -> float:
    """``value`` as a float; ValueError unless it is finite and >= 0."""
    v = finite(name, value)
    if not v >= 0:
        raise ValueError(f"{name} must be non-negative and finite, got {value!r}")
    return v


def in_range(
    name: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_closed: bool = False,
    hi_closed: bool = True,
) -> float:
    """``value`` as a float; ValueError unless it is finite and inside (lo, hi].

    ``lo_closed``/``hi_closed`` choose which ends belong to the interval (default: the
    half-open ``(lo, hi]`` that most physical bounds need, e.g. a positive quantity with a
    largest sensible value).
    """
    v = finite(name, value)
    ok_lo = v >= lo if lo_closed else v > lo
    ok_hi = v <= hi if hi_closed else v < hi
    if not (ok_lo and ok_hi):
        left = "[" if lo_closed else "("
        right = "]" if hi_closed else ")"
        raise ValueError(f"{name} must lie in {left}{lo:g}, {hi:g}{right}, got {value!r}")
    return v


def interval(name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    """``value`` as a pair ``(low, high)`` with ``lo < low <= high <= hi``, else ValueError."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    if isinstance(value, str | bytes) or not (is_real(a) and is_real(b)):
        raise ValueError(f"{name} must be a pair (low, high) of real numbers, got {value!r}")
    a, b = float(a), float(b)
    if not (math.isfinite(a) and math.isfinite(b) and lo < a <= b <= hi):
        raise ValueError(f"{name} must satisfy {lo:g} < low <= high <= {hi:g}, got {value!r}")
    return a, b


def integer(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` as an int in ``[lo, hi]`` (either bound optional); bools and floats refused."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        lo_s = "-inf" if lo is None else str(lo)
        hi_s = "inf" if hi is None else str(hi)
        raise ValueError(f"{name} must be an integer in [{lo_s}, {hi_s}], got {value!r}")
    return v


def one_of(name: str, value: Any, choices: tuple) -> Any:
    """``value`` itself if it is one of ``choices``, else a ValueError listing them."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value


def optional(check, name: str, value: Any, *args, **kwargs):
    """None passes through; anything else goes to ``check(name, value, *args, **kwargs)``."""
    return None if value is None else check(name, value, *args, **kwargs)
