"""Every named preset of the panel method in one table, with the one default of solver and env.

A preset is either one mesh at its own time step (:data:`MESH_PRESETS`: ``coarse``,
``paper``) or a pair of levels of one refinement family whose cycle means are
Richardson-extrapolated (:data:`EXTRAPOLATED_LEVELS`: ``rl``). :data:`DEFAULT_RESOLUTION`
(``rl``) is what :func:`solver.bem.make_swimmer`, the env (``backend="bem"``) and the
command line run when no resolution is given. A :class:`~solver.panel.stepper.Swimmer`
simulates one mesh, so it has no default: it needs a mesh preset or a
:class:`~solver.panel.geometry.Resolution`.

Each row says how far it is from the converged answer: cruise speed and cycle-mean power
against the mesh- and dt-converged reference (``benchmarks/results/bem_reference.json``,
whose own uncertainty, the GCI, is 2-7 % in speed and 5-12 % in power) on its 18 check
cases, as measured in ``benchmarks/results/bem_presets.json`` (the fixed-velocity case
holds its speed, so the speed range is over the 17 self-propelled cases). The ranges are
signed: positive is fast / over in power.

This module is plain data and imports no solver module, so every module of the panel
method (geometry, numerics, extrapolated) and the env's configuration can read it.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ACCURACY_SOURCE",
    "CUSTOM_RESOLUTION_STEPS",
    "DEFAULT_RESOLUTION",
    "EXTRAPOLATED_LEVELS",
    "MESH_PRESETS",
    "MESH_PRESET_STEPS",
    "PRESET_NAMES",
    "check_preset_name",
    "table_steps",
]

#: Where the accuracy ranges of the rows below were measured.
ACCURACY_SOURCE = "benchmarks/results/bem_presets.json"

#: The mesh presets: panel counts (``n_chord`` per side, ``n_span`` strips, ``n_tip`` across
#: each tip cap), chordwise spacing, the steps per cycle a swimmer of that mesh runs when
#: none is given, and the signed error ranges (fractions) against the converged reference.
MESH_PRESETS: dict[str, dict[str, Any]] = {
    # the former RL default (cosine spacing, 384 panels): the RL preset is now the
    # extrapolated "rl" pair, which is both closer and faster
    "coarse": {
        "n_chord": 16,
        "n_span": 10,
        "n_tip": 2,
        "chordwise": "cosine",
        "steps_per_cycle": 30,
        "speed_error": (0.093, 0.211),
        "power_error": (0.119, 0.322),
    },
    # Ayancik et al. (Methods, appendix A): 20 spanwise x 40 chordwise per side at 50 steps
    # per cycle, the resolution that reproduces the paper's numbers (and the middle level L2
    # of the reference's refinement family). Half-cosine chordwise spacing, with the
    # extrapolated Kutta condition it implies: of four spacing/Kutta variants the one whose
    # mean thrust and power change by < 2 % both when dt is halved and when the panels are
    # doubled (tests/test_bem_unsteady.py::test_convergence_paper_preset; cosine spacing:
    # -3.3 % thrust under dt halving, its tiny trailing-edge panels against a Kutta panel of
    # 0.4 U dt). Not converged: 3.0-8.2 % fast and 6.5-12.9 % over in power.
    "paper": {
        "n_chord": 40,
        "n_span": 20,
        "n_tip": 4,
        "chordwise": "half_cosine",
        "steps_per_cycle": 50,
        "speed_error": (0.030, 0.082),
        "power_error": (0.065, 0.129),
    },
}

#: The extrapolated presets: ``coarse`` and ``fine`` levels as (n_chord, n_span, n_tip,
#: steps per cycle) of one refinement family (panels and steps refined by the same ratio,
#: h_coarse / h_fine = fine n_chord / coarse n_chord), their chordwise spacing and free-wake
#: length [periods], the observed orders that combine them (the median over the check cases
#: of the order mapping the two levels onto the reference; recomputed in
#: tests/test_bem_extrapolated.py) and the signed error ranges of the combination.
EXTRAPOLATED_LEVELS: dict[str, dict[str, Any]] = {
    # the reinforcement-learning preset: 12 x 6 at 15 steps and 16 x 8 at 20 steps per cycle
    "rl": {
        "coarse": (12, 6, 2, 15),
        "fine": (16, 8, 2, 20),
        "chordwise": "half_cosine",
        # 2 periods changed the cruise speed by 1e-4 (20 x 10 panels, 30 steps, AR 2,
        # A* 0.4) and cost 1.7x the time
        "free_wake_cycles": 1.0,
        "speed_order": 1.12,
        "power_order": 1.33,
        "speed_error": (-0.063, 0.028),
        "power_error": (-0.036, 0.042),
    },
}

#: The resolution of make_swimmer, the env and the command line when none is given.
DEFAULT_RESOLUTION = "rl"
#: Steps per cycle of a custom :class:`~solver.panel.geometry.Resolution` when none is given.
CUSTOM_RESOLUTION_STEPS = 30
#: Every preset name: the extrapolated pairs first, then the mesh presets.
PRESET_NAMES: tuple[str, ...] = (*EXTRAPOLATED_LEVELS, *MESH_PRESETS)
#: Steps per cycle of each mesh preset (read from :data:`MESH_PRESETS`).
MESH_PRESET_STEPS: dict[str, int] = {k: v["steps_per_cycle"] for k, v in MESH_PRESETS.items()}


def check_preset_name(name: str) -> str:
    """``name`` if it names a preset, else ValueError naming every choice.

    The message lists the mesh presets and the extrapolated ones separately, since only the
    former are one mesh (what a Swimmer takes) and the latter are built by make_swimmer.
    """
    if isinstance(name, str) and name in PRESET_NAMES:
        return name
    raise ValueError(
        f"unknown resolution {name!r}; presets are {sorted(MESH_PRESETS)} or the extrapolated "
        f"{sorted(EXTRAPOLATED_LEVELS)} (or a solver.bem.Resolution for a mesh of your own)"
    )


def table_steps(resolution: Any) -> int:
    """Steps per cycle the table gives ``resolution`` when none is asked for.

    None is :data:`DEFAULT_RESOLUTION`; a preset name gives its row's steps (an extrapolated
    pair its fine level's, the steps it is named by); anything that is not a string (a
    :class:`~solver.panel.geometry.Resolution`) gives :data:`CUSTOM_RESOLUTION_STEPS`. An
    unknown name is a ValueError naming the choices.
    """
    if resolution is None:
        resolution = DEFAULT_RESOLUTION
    if not isinstance(resolution, str):
        return CUSTOM_RESOLUTION_STEPS
    name = check_preset_name(resolution)
    if name in EXTRAPOLATED_LEVELS:
        return int(EXTRAPOLATED_LEVELS[name]["fine"][3])
    return int(MESH_PRESETS[name]["steps_per_cycle"])
