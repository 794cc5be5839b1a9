"""The constants c1..c6 of the scaling laws: :class:`ScalingCoefficients` and their lookup.

:func:`get_coefficients` resolves a set from an object, a built-in name (the paper's
``"numerical"`` and ``"experimental"`` sets, or a ``<name>.json`` shipped in
``solver/data``) or a JSON path; every value is checked to be a finite real number of a
sane magnitude (:data:`COEFF_MAX`). :mod:`solver.laws.scaling` re-exports all of it.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver.validate import is_real

__all__ = [
    "COEFF_MAX",
    "DATA_DIR",
    "EXPERIMENTAL",
    "NUMERICAL",
    "ScalingCoefficients",
    "get_coefficients",
]
DATA_DIR = Path(__file__).parent.parent / "data"
#: Largest |c_i| a coefficient set may hold. The published sets stay below 76 (our BEM fit
#: below 21); a constant of 1e4 already makes C_T or C_P ~100x any measured value, so a
#: larger one is a corrupt file, not a law (1e300 gave a finite reward of -5.7e296).
COEFF_MAX = 1e4
_COEFF_KEYS = ("c1", "c2", "c3", "c4", "c5", "c6")


# --------------------------------------------------------------------------- coefficients
@dataclass(frozen=True)
class ScalingCoefficients:
    """The six constants c1..c6 of the thrust and power laws, with provenance.

    ``name`` is the key under which :func:`get_coefficients` finds the set; ``source``
    says where the numbers come from (publication, or the sweep that fitted them).
    """

    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float
    name: str = "custom"
    source: str = ""

    def __post_init__(self) -> None:
        for key in _COEFF_KEYS:
            value = getattr(self, key)
            if not is_real(value):
                raise ValueError(f"ScalingCoefficients.{key} must be a real number, got {value!r}")
            if not np.isfinite(value):
                raise ValueError(f"ScalingCoefficients.{key} must be finite, got {value!r}")
            if abs(value) > COEFF_MAX:
                raise ValueError(
                    f"ScalingCoefficients.{key} must satisfy |{key}| <= {COEFF_MAX:g}, "
                    f"got {value!r}"
                )

    @property
    def thrust(self) -> tuple[float, float, float]:
        """(c1, c2, c3): thrust-law constants."""
        return (self.c1, self.c2, self.c3)

    @property
    def power(self) -> tuple[float, float, float]:
        """(c4, c5, c6): power-law constants."""
        return (self.c4, self.c5, self.c6)

    def as_array(self) -> np.ndarray:
        """c1..c6 as a float64 array (for compiled kernels)."""
        return np.array([self.c1, self.c2, self.c3, self.c4, self.c5, self.c6], dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON-serialisable)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ScalingCoefficients:
        """Build from a mapping with keys c1..c6 (and optionally name, source).

        ValueError for a missing key or a value that is not a real number (null, a list, a
        string), naming the key.
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"a coefficient set must be a mapping of c1..c6, got {data!r}")
        missing = [k for k in _COEFF_KEYS if k not in data]
        if missing:
            raise ValueError(f"coefficient set is missing {missing}")
        for k in _COEFF_KEYS:
            if not is_real(data[k]):
                raise ValueError(f"coefficient {k} must be a real number, got {data[k]!r}")
        return cls(
            *(float(data[k]) for k in ("c1", "c2", "c3", "c4", "c5", "c6")),
            name=str(data.get("name", "custom")),
            source=str(data.get("source", "")),
        )

    def save(self, path: str | os.PathLike) -> Path:
        """Write the set as JSON, atomically (temp file + rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            json.dump(self.to_dict(), fh, indent=2)
            fh.write("\n")
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> ScalingCoefficients:
        """Read a set written by :meth:`save`; a ValueError names ``path`` on bad content.

        The file must hold a JSON object with real-number keys c1..c6 (see
        :meth:`from_dict`); a parse error or a bad value is reported with the file name.
        """
        with open(path) as fh:
            try:
                data = json.load(fh)
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                raise ValueError(
                    f"coefficient file {str(path)!r} is not valid JSON: {exc}"
                ) from None
        try:
            return cls.from_dict(data)
        except ValueError as exc:
            raise ValueError(f"coefficient file {str(path)!r}: {exc}") from None


_PAPER = "Ayancik et al. (2019), J. Fluid Mech."
#: Fitted to the paper's self-propelled BEM simulations (its Fig. 9a,b caption).
NUMERICAL = ScalingCoefficients(
    2.83, 3.214, 0.5904, 5.033, 17.34, 6.645, name="numerical", source=_PAPER + ", BEM fit"
)
#: Fitted to the paper's fixed-velocity water-channel experiments (its Fig. 9c,d caption).
EXPERIMENTAL = ScalingCoefficients(
    3.908, 10.9, 0.9746, 7.024, -64.31, 75.97, name="experimental", source=_PAPER + ", experiments"
)
_BUILTIN = {"numerical": NUMERICAL, "experimental": EXPERIMENTAL}


def get_coefficients(coeffs: str | os.PathLike | ScalingCoefficients) -> ScalingCoefficients:
    """Resolve a coefficient set from an object, a built-in name, a shipped name or a path.

    A *bare name* (a str with no path separator and no suffix, case-insensitive) is a
    built-in: ``"numerical"``, ``"experimental"``, or any ``<name>.json`` shipped in
    ``solver/data`` (e.g. ``"bem"``, the refit to this project's own BEM). Anything else
    (an ``os.PathLike``, or a str with a separator or a suffix) is a path to a JSON file
    written by :meth:`ScalingCoefficients.save`, loaded as named: never a shipped file.
    """
    if isinstance(coeffs, ScalingCoefficients):
        return coeffs
    if isinstance(coeffs, os.PathLike):
        return _load_path(Path(coeffs), coeffs)
    if not isinstance(coeffs, str):
        raise ValueError(
            f"coefficients must be a set name, a JSON path or a ScalingCoefficients, got {coeffs!r}"
        )
    known = sorted(set(_BUILTIN) | {p.stem for p in DATA_DIR.glob("*.json")})
    seps = {os.sep, "/"} | ({os.altsep} if os.altsep else set())
    if any(sep in coeffs for sep in seps) or Path(coeffs).suffix:
        return _load_path(Path(coeffs), coeffs)
    key = coeffs.lower()
    if key in _BUILTIN:
        return _BUILTIN[key]
    shipped = DATA_DIR / f"{key}.json"
    if shipped.is_file():
        return ScalingCoefficients.load(shipped)
    raise ValueError(
        f"unknown coefficient set {coeffs!r}: use one of {known} or a JSON path "
        f"(a bare name is never a file: write ./{coeffs}.json or ./{coeffs})"
    )


def _load_path(path: Path, given: Any) -> ScalingCoefficients:
    """The set in the JSON file ``path``; ValueError naming it when it is not a file."""
    if not path.is_file():
        raise ValueError(f"coefficient file {str(given)!r} does not exist (or is not a file)")
    return ScalingCoefficients.load(path)
