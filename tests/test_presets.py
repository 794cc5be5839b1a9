"""The one preset table of the panel method: every reader agrees with it, names are checked.

:mod:`solver.panel.presets` owns every named preset (meshes, their steps per cycle, the
extrapolated pairs and their orders) and the one default of solver and env. These tests
read each consumer (geometry, numerics, extrapolated, the Swimmer, make_swimmer, the env's
config and backend, the command line) against the table, without running a cycle: the
Swimmer's body build is stopped once its numerics are set (one real build checks the
end-to-end path on the cheap mesh).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from solver.panel import extrapolated, stepper
from solver.panel.extrapolated import EXTRAPOLATED_PRESETS, default_steps, make_swimmer
from solver.panel.geometry import RESOLUTIONS, Resolution, resolve_resolution
from solver.panel.numerics import Numerics
from solver.panel.presets import (
    ACCURACY_SOURCE,
    CUSTOM_RESOLUTION_STEPS,
    DEFAULT_RESOLUTION,
    EXTRAPOLATED_LEVELS,
    MESH_PRESETS,
    PRESET_NAMES,
    table_steps,
)
from swimenv.backends.bem import BEMBackend
from swimenv.envs.config import BEM_DEFAULTS, make_config

ROOT = Path(__file__).resolve().parents[1]
#: A name that is none of the presets, and more hostile ones: each must be refused with the
#: list of choices (not accepted, not a KeyError, not a silent default).
BAD_NAMES = ["fine", "", "RL", " rl", "rl ", "Coarse", "paper\n", "ultra", "default", "none"]


class _Built(Exception):
    """Raised in place of the Swimmer's body build: carries the numerics it was given."""


@pytest.fixture
def swimmer_numerics(monkeypatch):
    """Numerics a Swimmer (or make_swimmer) would run, without building the mesh."""

    def stop(self, thickness):
        raise _Built(self.numerics)

    monkeypatch.setattr(stepper.Swimmer, "_build_body", stop)

    def numerics_of(factory, *args, **kwargs) -> Numerics:
        with pytest.raises(_Built) as got:
            factory(*args, **kwargs)
        return got.value.args[0]

    return numerics_of


# -- the table is the only source ---------------------------------------------------------
def test_the_mesh_presets_are_the_table_rows():
    assert set(RESOLUTIONS) == set(MESH_PRESETS)
    for name, row in MESH_PRESETS.items():
        res = resolve_resolution(name)
        assert (res.n_chord, res.n_span, res.n_tip, res.chordwise) == (
            row["n_chord"], row["n_span"], row["n_tip"], row["chordwise"],
        )  # fmt: skip
        assert Numerics(resolution=name).steps_per_cycle == row["steps_per_cycle"]
    # the paper's own resolution: 40 x 20 per side, 4 across the tip, 50 steps
    paper = MESH_PRESETS["paper"]
    assert (paper["n_chord"], paper["n_span"], paper["n_tip"], paper["steps_per_cycle"]) == (
        40, 20, 4, 50,
    )  # fmt: skip


def test_the_extrapolated_pairs_are_the_table_rows():
    assert set(EXTRAPOLATED_PRESETS) == set(EXTRAPOLATED_LEVELS)
    for name, row in EXTRAPOLATED_LEVELS.items():
        preset = EXTRAPOLATED_PRESETS[name]
        for level, num in (("coarse", preset.coarse), ("fine", preset.fine)):
            res = num.resolution
            assert (res.n_chord, res.n_span, res.n_tip, num.steps_per_cycle) == row[level]
            assert res.chordwise == row["chordwise"]
            assert num.free_wake_cycles == row["free_wake_cycles"]
        assert (preset.speed_order, preset.power_order) == (row["speed_order"], row["power_order"])
        # one refinement family: panels and steps refined by the same ratio
        c, f = row["coarse"], row["fine"]
        assert f[0] / c[0] == f[1] / c[1] == f[3] / c[3] == preset.ratio > 1
        assert preset.steps_per_cycle == table_steps(name) == f[3]


def test_solver_env_and_command_line_share_one_default(swimmer_numerics):
    from training.common.cli import BEM_RESOLUTIONS, add_bem_numerics

    assert DEFAULT_RESOLUTION == "rl" and DEFAULT_RESOLUTION in EXTRAPOLATED_LEVELS
    assert BEM_DEFAULTS["resolution"] == DEFAULT_RESOLUTION
    assert make_config({"backend": "bem"}).resolution == DEFAULT_RESOLUTION
    assert BEM_RESOLUTIONS == PRESET_NAMES
    parser = argparse.ArgumentParser()
    add_bem_numerics(parser)
    args = parser.parse_args([])
    assert (args.resolution, args.steps_per_cycle) == (DEFAULT_RESOLUTION, None)
    # make_swimmer without a resolution builds the default pair (both levels' numerics)
    built = []

    class Pair:
        def __init__(self, *a, preset, **kw):
            built.append(preset)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(extrapolated, "ExtrapolatedSwimmer", Pair)
        make_swimmer(2.0, 0.1, initial_speed=0.2)
    assert built == [DEFAULT_RESOLUTION]
    assert BEMBackend(aspect_ratio=2.0, lighthill=0.1).steps_per_cycle == table_steps(None)
    # a Numerics object names its own mesh: make_swimmer then builds that one Swimmer
    own = Numerics(resolution="coarse", steps_per_cycle=12)
    assert swimmer_numerics(make_swimmer, 2.0, 0.1, initial_speed=0.2, numerics=own) == own
    assert BEMBackend(aspect_ratio=2.0, lighthill=0.1, numerics=own).steps_per_cycle == 12


@pytest.mark.parametrize("name", PRESET_NAMES)
def test_every_preset_runs_the_same_steps_everywhere(name, swimmer_numerics):
    steps = table_steps(name)
    assert default_steps(name) == steps
    assert make_config({"backend": "bem", "resolution": name}).steps_per_cycle == steps
    assert BEMBackend(aspect_ratio=2.0, lighthill=0.1, resolution=name).steps_per_cycle == steps
    if name in EXTRAPOLATED_LEVELS:
        assert EXTRAPOLATED_PRESETS[name].steps_per_cycle == steps
        with pytest.raises(ValueError, match="make_swimmer"):  # two meshes, not one Swimmer
            stepper.Swimmer(2.0, 0.1, initial_speed=0.2, resolution=name)
    else:
        for factory in (stepper.Swimmer, make_swimmer):
            num = swimmer_numerics(factory, 2.0, 0.1, initial_speed=0.2, resolution=name)
            assert num.steps_per_cycle == steps and num.resolution == RESOLUTIONS[name]
        # a given step count still wins
        num = swimmer_numerics(
            stepper.Swimmer, 2.0, 0.1, initial_speed=0.2, resolution=name, steps_per_cycle=64
        )
        assert num.steps_per_cycle == 64


def test_coarse_runs_the_env_steps_end_to_end():
    # the real constructor (mesh, body system, wake parameters) on the cheap preset: before
    # the one table, Swimmer(resolution="coarse") ran 50 steps and the env's coarse 30
    sw = stepper.Swimmer(2.0, 0.1, initial_speed=0.2, resolution="coarse")
    assert sw.steps_per_cycle == MESH_PRESETS["coarse"]["steps_per_cycle"] == 30
    assert sw.wake_params.drop_chunk == 30
    assert sw.mesh.info["resolution"] == RESOLUTIONS["coarse"]


def test_a_custom_mesh_runs_the_custom_steps(swimmer_numerics):
    res = Resolution(6, 3, 2, chordwise="half_cosine")
    assert default_steps(res) == table_steps(res) == CUSTOM_RESOLUTION_STEPS
    num = swimmer_numerics(stepper.Swimmer, 2.0, 0.1, initial_speed=0.2, resolution=res)
    assert num.steps_per_cycle == CUSTOM_RESOLUTION_STEPS
    assert make_config({"backend": "bem", "resolution": res}).steps_per_cycle == (
        CUSTOM_RESOLUTION_STEPS
    )


def test_a_swimmer_without_a_mesh_is_refused_with_the_way_to_the_default():
    with pytest.raises(ValueError, match=r"needs a resolution.*make_swimmer") as err:
        stepper.Swimmer(2.0, 0.1, initial_speed=0.2)
    assert "['coarse', 'paper']" in str(err.value) and "'rl'" in str(err.value)
    with pytest.raises(ValueError, match="needs a resolution"):
        Numerics()
    # another bad field is still named first, whatever the mesh
    with pytest.raises(ValueError, match="te_factor"):
        Numerics(te_factor=0.0)


# -- bad names ----------------------------------------------------------------------------
CHOICES = r"presets are \['coarse', 'paper'\] or the extrapolated \['rl'\]"


@pytest.mark.parametrize("name", BAD_NAMES)
def test_a_bad_preset_name_is_refused_naming_the_choices(name):
    for build in (
        lambda: table_steps(name),
        lambda: default_steps(name),
        lambda: default_steps(name, 20),
        lambda: resolve_resolution(name),
        lambda: Numerics(resolution=name),
        lambda: stepper.Swimmer(2.0, 0.1, initial_speed=0.2, resolution=name),
        lambda: make_swimmer(2.0, 0.1, initial_speed=0.2, resolution=name),
        lambda: make_config({"backend": "bem", "resolution": name}),
        lambda: BEMBackend(aspect_ratio=2.0, lighthill=0.1, resolution=name),
    ):
        with pytest.raises(ValueError, match=CHOICES):
            build()


@pytest.mark.parametrize("value", [5, 2.0, b"rl", ["rl"], ("coarse",), {"n_chord": 16}])
def test_a_resolution_that_is_not_a_name_or_a_mesh_is_refused(value):
    with pytest.raises(ValueError, match="preset name or a Resolution"):
        Numerics(resolution=value)
    with pytest.raises(ValueError, match="resolution"):
        make_config({"backend": "bem", "resolution": value})


def test_an_extrapolated_name_is_not_one_mesh():
    with pytest.raises(ValueError, match=r"pair of extrapolated levels.*\['coarse', 'paper'\]"):
        resolve_resolution("rl")
    with pytest.raises(ValueError, match=r"validated at steps_per_cycle=20 only"):
        default_steps("rl", 30)
    with pytest.raises(ValueError, match=r"validated at steps_per_cycle=20 only"):
        make_swimmer(2.0, 0.1, initial_speed=0.2, steps_per_cycle=30)  # the default is rl


# -- each row says how far it is from the converged answer --------------------------------
def test_the_accuracy_of_each_row_is_the_measured_one():
    """The signed error ranges in the table are those of the committed measurement."""
    measured = json.loads((ROOT / ACCURACY_SOURCE).read_text())["candidates"]
    by_level = {c["level"]: c for c in measured.values()}
    rows = {
        "coarse30": MESH_PRESETS["coarse"],
        "L2": MESH_PRESETS["paper"],
        "rl": EXTRAPOLATED_LEVELS["rl"],
    }
    for level, row in rows.items():
        errors = by_level[level]["errors"]
        free = [e["speed"] for case, e in errors.items() if "fixed" not in case]
        power = [e["power"] for e in errors.values()]
        assert row["speed_error"] == pytest.approx((min(free), max(free)), abs=5e-4), level
        assert row["power_error"] == pytest.approx((min(power), max(power)), abs=5e-4), level
    # the paper level is the reference's middle level: the same numbers from its own file
    reference = json.loads((ROOT / "benchmarks/results/bem_reference.json").read_text())
    assert reference["levels"]["L2"]["n_chord"] == MESH_PRESETS["paper"]["n_chord"]
    assert reference["levels"]["L2"]["steps"] == MESH_PRESETS["paper"]["steps_per_cycle"]
    paper_speed = [
        c["speed"]["levels"][1] / c["speed"]["reference"] - 1
        for c in reference["cases"]
        if c["case"]["mode"] == "self_propelled"
    ]
    lo, hi = MESH_PRESETS["paper"]["speed_error"]
    assert (min(paper_speed), max(paper_speed)) == pytest.approx((lo, hi), abs=5e-4)
