"""Surrogate-vs-BEM comparison on a tiny setting: structure, consistency, files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from solver.laws.cruise import cruise
from training.study.compare import aspect_ratio_block, aspect_ratio_blocks, compare, register

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    result = compare(
        out,
        aspect_ratios=(1.0, 2.0),
        frequencies=(1.0,),
        amplitudes=(0.4,),
        sequences={"switch": [(1.0, 0.4, 1), (2.0, 0.4, 1)]},
        resolution="coarse",  # the pipeline, cheaply (the rl preset fixes 20 steps)
        steps_per_cycle=8,
        tol=1e-2,
        max_cycles=2,
        progress=False,
    )
    return out, result


def test_compare_tiny(tiny):
    out, result = tiny
    assert list(result["aspect_ratios"]) == ["1", "2"]
    # every coefficient set, the refit "bem" (shipped in solver/data/bem.json) included
    assert result["coefficient_sets"] == ["numerical", "experimental", "bem"]
    block = aspect_ratio_block(result, 2)
    assert block["aspect_ratio"] == 2.0
    row = block["grid"][0]
    # the NUMERICAL prediction is the scaling-law cruise; the law error is simulated (BEM)
    # over predicted (law) minus one, as in every report
    u_law = cruise(2.0, 0.4, 0.1).speed(1.0, 0.1)
    assert row["law_numerical_speed"] == pytest.approx(u_law, rel=1e-12)
    for name in result["coefficient_sets"]:
        u, p = row[f"law_{name}_speed"], row[f"law_{name}_power"]
        assert row[f"law_{name}_speed_error"] == pytest.approx(row["bem_speed"] / u - 1)
        assert row[f"law_{name}_power_error"] == pytest.approx(row["bem_power"] / p - 1)
        # one gait: mean and max of |error| are that gait's
        assert block["mean_abs_error"][name]["speed"] == pytest.approx(
            abs(row[f"law_{name}_speed_error"])
        )
        assert block["max_abs_error"][name]["power"] == pytest.approx(
            abs(row[f"law_{name}_power_error"])
        )
    # the sets' laws differ, so their predictions for the same gait do
    assert row["law_numerical_speed"] != row["law_bem_speed"]
    # the per-AR block depends on the AR
    assert result["aspect_ratios"]["1"]["grid"][0]["bem_speed"] != row["bem_speed"]


def test_compare_sequences_share_one_bem_run(tiny):
    _, result = tiny
    seq = aspect_ratio_block(result, 2)["sequences"]["switch"]
    assert len(seq["bem_speed"]) == len(seq["surrogate_speed"]) == 2
    # the unprefixed surrogate keys are the NUMERICAL surrogate's (the env's default)
    assert seq["surrogate_speed"] == seq["surrogates"]["numerical"]["surrogate_speed"]
    rms = np.sqrt(np.mean((np.divide(seq["bem_speed"], seq["surrogate_speed"]) - 1) ** 2))
    assert seq["speed_rms_error"] == pytest.approx(rms)
    for name, sur in seq["surrogates"].items():
        # every set against the one BEM run of the sequence
        rms = np.sqrt(np.mean((np.divide(seq["bem_power"], sur["surrogate_power"]) - 1) ** 2))
        assert sur["power_rms_error"] == pytest.approx(rms), name
        # one sequence: the pooled RMS is that sequence's
        pooled = aspect_ratio_block(result, 2)["sequence_rms_error"][name]
        assert pooled["speed"] == pytest.approx(sur["speed_rms_error"])
    assert seq["surrogates"]["bem"]["surrogate_speed"] != seq["surrogate_speed"]
    # U ~ f at fixed A*: doubling f speeds both backends up
    assert seq["bem_speed"][1] > seq["bem_speed"][0]
    assert seq["surrogate_speed"][1] > seq["surrogate_speed"][0]
    # a timing is reported, never asserted (tests do not depend on the machine's load)
    ratio = aspect_ratio_block(result, 1)["bem_over_surrogate_time"]
    assert np.isfinite(ratio) and ratio > 0


def test_compare_files(tiny, capsys):
    from training.study.compare_report import print_result as _print

    out, result = tiny
    saved = json.loads((out / "compare.json").read_text())
    assert (
        saved["aspect_ratios"]["2"]["grid"][0]["bem_speed"]
        == (result["aspect_ratios"]["2"]["grid"][0]["bem_speed"])
    )
    assert saved["units"]["power"] == "W"
    assert (out / "compare.png").stat().st_size > 10_000
    _print(result)
    text = capsys.readouterr().out
    assert "seq RMS dU" in text and "AR 1" in text and "experimental" in text


def test_reader_accepts_the_former_single_ar_layout():
    old = json.loads((RESULTS / "compare.json").read_text())
    blocks = aspect_ratio_blocks(old)
    if "aspect_ratios" not in old:  # until the lead reruns compare on the new layout
        assert list(blocks) == [f"{old['aspect_ratio']:g}"]
    assert aspect_ratio_block(old, 2)["grid"][0]["law_numerical_speed_error"] is not None
    with pytest.raises(KeyError, match="no AR 3"):
        aspect_ratio_block(old, 3)


def test_cli_takes_several_aspect_ratios():
    import argparse

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["compare", "--aspect-ratio", "1", "4"])
    assert args.aspect_ratio == [1.0, 4.0]
    assert parser.parse_args(["compare"]).aspect_ratio == [1.0, 2.0, 4.0, 10.0]
