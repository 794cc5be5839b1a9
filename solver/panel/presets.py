"""The named presets of the panel method as plain data: one table that numerics.py,
extrapolated.py (and through :mod:`solver.bem` the env) read.

It imports no solver module, so every module of the panel method can import it: the
:class:`~solver.panel.numerics.Numerics` dataclass refuses an extrapolated preset's name
from here, and :mod:`solver.panel.extrapolated` builds its two levels from here."""

from __future__ import annotations

from typing import Any

__all__ = [
    "CUSTOM_RESOLUTION_STEPS",
    "EXTRAPOLATED_LEVELS",
    "MESH_PRESET_STEPS",
]

#: Steps per cycle of the named mesh presets when none is given: ``coarse`` 30 (the former
#: RL default), ``paper`` 50 (its convergence test); a custom Resolution 30.
MESH_PRESET_STEPS = {"coarse": 30, "paper": 50}
CUSTOM_RESOLUTION_STEPS = 30

#: The extrapolated presets by name (pairs of levels of one refinement family, see
#: :mod:`solver.panel.extrapolated`): ``coarse`` and ``fine`` as (n_chord, n_span, n_tip, steps),
#: and the fields of :class:`~solver.panel.extrapolated.ExtrapolatedPreset` that
#: combine them (refinement ratio, observed orders).
EXTRAPOLATED_LEVELS: dict[str, dict[str, Any]] = {
    # the reinforcement-learning preset: 12 x 6 at 15 steps and 16 x 8 at 20 steps per cycle
    "rl": {
        "coarse": (12, 6, 2, 15),
        "fine": (16, 8, 2, 20),
        "ratio": 16 / 12,
        "speed_order": 1.12,
        "power_order": 1.33,
    },
}
