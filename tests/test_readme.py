"""The README cannot go stale: every Python block runs, every command line parses.

Python blocks (```python) are executed as they stand, each in a fresh namespace, in a
temporary working folder (a block may write files). Shell blocks (```bash) are not run
(they install packages or train for minutes); each ``swimenv ...`` / ``swimenv-train ...``
line in them is parsed by the real argument parser instead, so a renamed subcommand or
flag, or a value of the wrong type, fails here.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
_BLOCK = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def _blocks(lang: str) -> list[tuple[int, str]]:
    text = README.read_text()
    return [
        (text[: m.start()].count("\n") + 1, m.group(2))
        for m in _BLOCK.finditer(text)
        if m.group(1) == lang
    ]


def _command_lines() -> list[tuple[int, list[str]]]:
    """``swimenv``/``swimenv-train`` invocations of the shell blocks, continuations joined."""
    out = []
    for line0, body in _blocks("bash"):
        joined = body.replace("\\\n", " ")
        for i, raw in enumerate(joined.splitlines()):
            for part in re.split(r"&&|;", raw.split("#", 1)[0]):
                words = shlex.split(part)
                if words and words[0] in ("swimenv", "swimenv-train"):
                    out.append((line0 + i, words))
    return out


def test_readme_has_blocks():
    assert len(_blocks("python")) >= 2
    assert len(_command_lines()) >= 8


@pytest.mark.parametrize(("line", "code"), _blocks("python"), ids=lambda v: f"L{v}")
def test_python_block_runs(line, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"README.md:{line}", "exec"), {"__name__": "__readme__"})


@pytest.mark.parametrize(
    ("line", "words"), _command_lines(), ids=lambda v: f"L{v}" if isinstance(v, int) else ""
)
def test_command_line_parses(line, words):
    from training.cli import build_parser
    from training.learning.train import build_train_parser

    if words[0] == "swimenv":
        parser, argv = build_parser(), words[1:]
    else:
        parser, argv = build_train_parser(), words[1:]
    try:
        parser.parse_args(argv)
    except SystemExit as exc:  # argparse reports bad flags by exiting with status 2
        pytest.fail(f"README.md:{line}: {' '.join(words)!r} does not parse ({exc.code})")


def _json(name: str) -> dict:
    import json

    return json.loads((README.parent / "benchmarks" / "results" / name).read_text())


def _figures() -> list[tuple[str, str]]:
    """(what, the text the README must contain), the text made from the committed results."""
    from training.study.compare import aspect_ratio_block

    env = _json("env_speed.json")
    train = _json("training.json")["results"]
    fid = _json("transfer.json")["fidelity"]
    # the README quotes AR 2 (either layout of compare.json: per-AR blocks or the former one)
    grid = aspect_ratio_block(_json("compare.json"), 2)["grid"]

    def span(values, scale=100.0):
        return f"{min(values) * scale:.1f}-{max(values) * scale:.1f} %"

    return [
        ("env speed ratio", f"{env['ratios']['single_vs_cartpole']:.2f}x CartPole-v1"),
        ("vector speed", f"{env['median']['swimmer_vector_1024'] / 1e6:.2f}M env-steps/s"),
        ("training time", f"{train['numerical']['train_wall_time_s']:.0f} s of training each"),
        (
            "PPO numerical speed error",
            f"| numerical | 5e5 | {train['numerical']['mean_abs_speed_error']:.2%}".replace(
                "%", " %"
            ),
        ),
        # the README says "slower" / "more power" / "less power": the spans of the magnitudes
        ("transfer speed", span([-r["law_speed_error"] for r in fid])),
        ("transfer power", span([r["law_power_error_same_speed"] for r in fid])),
        ("compare speed", span([-r["law_numerical_speed_error"] for r in grid])),
        ("compare power", span([-r["law_numerical_power_error"] for r in grid])),
        *[(f"BEM preset row {i}", row) for i, row in enumerate(_preset_rows())],
        *[(f"learn --backend bem row {i}", row) for i, row in enumerate(_learn_bem_rows())],
        *[(f"learn --backend bem seeds row {i}", row) for i, row in enumerate(_seed_rows())],
        ("wake memory speed", span(_sequence_rms("speed"))),
        (
            "boundary layer step cost",
            f"adds {100 * _json('bl_validation/step_cost.json')['boundary_layer_cost']:.1f} %",
        ),
        ("boundary layer validation speeds", _bl_speeds()),
        ("wake memory power", span(_sequence_rms("power"))),
        (
            "BEM env speed",
            f"runs {_json('bem_speed.json')['env']['threads_1']['cycles_per_s']:.1f}",
        ),
    ]


def _bl_speeds() -> str:
    rows = [r for r in _json("bl_validation/bl_validation.json")["cases"] if not r["rod"]]
    lo, hi = min(r["speed"] for r in rows), max(r["speed"] for r in rows)
    return f"U {lo:.2f}-{hi:.2f} m/s on the wing's friction alone"


def _learn_bem_rows() -> list[str]:
    from training.learning.learn_bem_report import readme_rows

    return readme_rows(_json("learn_bem/learn.json"))


def _seed_rows() -> list[str]:
    from training.learning.learn_bem_report import seeds_readme_rows

    return seeds_readme_rows(_json("learn_bem/seeds/seeds.json"))


def _sequence_rms(quantity: str) -> list[float]:
    """The bem+memory surrogate's RMS error on the compare sequences, per AR."""
    blocks = _json("compare.json")["aspect_ratios"].values()
    return [b["sequence_rms_error"]["bem+memory"][quantity] for b in blocks]


def _preset_rows() -> list[str]:
    """The preset table rows, made by the benchmark's own formatter from its JSON."""
    import sys

    sys.path.insert(0, str(README.parent / "benchmarks"))
    from bench_bem_presets import table_rows

    return table_rows(_json("bem_presets.json"))


@pytest.mark.parametrize(("what", "text"), _figures(), ids=lambda v: str(v)[:30])
def test_readme_figures_match_results(what, text):
    assert text in README.read_text(), f"README's {what} figure is stale: expected {text!r}"
