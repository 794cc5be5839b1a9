"""Robustness of what the user sees: seeded baselines, tables in a terminal, progress,
output folders that keep earlier results, benchmark reruns beside the committed results,
and figures that say what they show."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from agents import RandomAgent


# ------------------------------------------------------------------ RandomAgent seeding
def _episode_return(env, agent, seed=1, cycles=12) -> float:
    obs, _ = env.reset(seed=seed)
    total = 0.0
    for _ in range(cycles):
        action, _ = agent.predict(obs)
        obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        if terminated or truncated:
            break
    return total


def test_random_agent_follows_the_env_seed():
    env = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(env)
    returns = [_episode_return(env, agent) for _ in range(3)]
    assert returns[0] == returns[1] == returns[2]
    # another env seed, or another agent seed, is another stream
    assert _episode_return(env, agent, seed=2) != returns[0]
    assert _episode_return(env, RandomAgent(env, seed=5)) != returns[0]
    # a fresh agent on a fresh env reproduces the first return
    env2 = gym.make(swimenv.ENV_ID)
    assert _episode_return(env2, RandomAgent(env2)) == returns[0]


def test_random_agent_in_the_episode_runner_follows_the_episode_env():
    from training.common.episode import run_episode

    probe = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(probe, seed=3)  # made with another env, as evaluate does
    env = gym.make(swimenv.ENV_ID)
    totals = [run_episode(env, agent, seed=1, cycles=10).total_reward for _ in range(3)]
    assert totals[0] == totals[1] == totals[2]


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3"])
def test_random_agent_rejects_a_bad_seed(seed):
    with pytest.raises(ValueError, match="non-negative integer"):
        RandomAgent(gym.make(swimenv.ENV_ID), seed=seed)


def test_random_agent_unseeded_reset_continues_the_stream():
    env = gym.make(swimenv.ENV_ID)
    agent = RandomAgent(env)
    obs, _ = env.reset(seed=1)
    a1 = agent.predict(obs)[0]
    obs, _ = env.reset()
    a2 = agent.predict(obs)[0]
    assert not np.array_equal(a1, a2)


# ------------------------------------------------------------------ tables in a terminal
def _plain_cells(table) -> list[str]:
    from rich.text import Text

    return [
        Text.from_markup(str(cell)).plain for col in table.columns for cell in col.cells if cell
    ]


def _assert_fits_whole(table, width: int) -> None:
    from training.common.tables import render_text

    text = render_text(table, width)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= width
    assert "\u2026" not in text  # no ellipsis: nothing cut
    for cell in _plain_cells(table):
        assert any(cell in line for line in lines), f"cell {cell!r} not whole at {width}"


def _captured_tables(monkeypatch, module) -> list:
    seen: list = []
    monkeypatch.setattr(module, "print_tables", lambda tables, *a, **k: seen.extend(tables))
    return seen


def test_no_forced_width_tables_follow_columns(monkeypatch):
    from training.common.tables import console

    monkeypatch.setenv("COLUMNS", "80")
    assert console(140).width == 80  # the user's COLUMNS wins over a report's preference
    monkeypatch.delenv("COLUMNS")
    assert console(140).width == 140  # piped (not a terminal): the report's width


@pytest.mark.parametrize("width", [80, 150])
def test_demo_and_evaluate_tables_fit_the_terminal_and_keep_every_cell(
    monkeypatch, tmp_path, width
):
    import training.assess.demo as demo
    import training.assess.evaluate as evaluate

    seen = _captured_tables(monkeypatch, demo)
    demo.run_demo(out_dir=tmp_path, cycles=12)
    ev = evaluate.evaluate_targets({}, {}, targets=[0.2, 0.3], cycles=4, settle=2)
    seen += evaluate.report_tables(ev)
    assert len(seen) == 2
    for table in seen:
        _assert_fits_whole(table, width)


@pytest.mark.parametrize("width", [80, 150])
def test_transfer_tables_fit_and_keep_every_cell(monkeypatch, capsys, width):
    import json
    from pathlib import Path

    import training.transfer.report as report

    summary = json.loads(
        (Path(__file__).parents[1] / "benchmarks/results/transfer.json").read_text()
    )
    seen = _captured_tables(monkeypatch, report)
    report.print_transfer(summary)
    assert len(seen) == 2
    for table in seen:
        _assert_fits_whole(table, width)


def test_split_parts_repeat_the_row_name_and_say_which_part():
    from training.common.tables import add_row, fit, new_table, render_text

    t = new_table("wide", [f"column number {i}" for i in range(12)])
    add_row(t, "row-name", *[f"{i:.6f}" for i in range(11)])
    parts = fit(t, 80)
    assert len(parts) > 1
    text = render_text(t, 80)
    assert text.count("row-name") == len(parts)
    assert f"(part {len(parts)} of {len(parts)})" in text


# ------------------------------------------------------------------ evaluate: progress, folders
def _evaluate(tmp_path, *extra) -> int:
    from training.cli import main

    argv = ["evaluate", "--random", "--targets", "0.2", "--cycles", "6", "--settle", "2",
            "--tracking-changes", "1", "--tracking-episodes", "1",
            "--out", str(tmp_path / "evaluation"), *extra]  # fmt: skip
    return main(argv)


def test_evaluate_keeps_an_earlier_evaluation_and_says_where_it_wrote(tmp_path, capsys):
    import json

    assert _evaluate(tmp_path) == 0
    first = (tmp_path / "evaluation" / "evaluation.json").read_bytes()
    capsys.readouterr()
    assert _evaluate(tmp_path, "--seed", "3") == 0
    out = capsys.readouterr().out
    second = tmp_path / "evaluation_2"
    assert (tmp_path / "evaluation" / "evaluation.json").read_bytes() == first  # kept
    assert json.loads((second / "evaluation.json").read_text())["out_dir"] == str(second)
    assert f"writing to {second}" in out and f"wrote {second}/" in out
    assert _evaluate(tmp_path, "--seed", "4", "--overwrite") == 0
    assert (tmp_path / "evaluation" / "evaluation.json").read_bytes() != first
    assert not (tmp_path / "evaluation_3").exists()


def test_evaluate_shows_episode_and_cycle_progress(tmp_path, capsys):
    assert _evaluate(tmp_path) == 0
    err = capsys.readouterr().err
    # a bar over the episodes (2 agents x 1 target, then 2 tracking episodes) and one per
    # episode over its cycles, labelled with the agent and the target
    assert "evaluate (targets)" in err and "2/2" in err
    assert "evaluate (tracking)" in err
    assert "random U_t=0.2 m/s" in err and "cycle" in err


def test_evaluate_progress_is_silent_when_asked(tmp_path, capsys):
    from training.assess.evaluate import evaluate_targets

    evaluate_targets({}, {}, targets=[0.2], cycles=3, settle=1)
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------------ benchmark reruns
ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
#: Benchmarks the README documents whose output is a case folder they resume from
#: (hours of BEM): they write under benchmarks/results/ by design, to extend the reference.
CASE_FOLDER_RUNS = {"bem_reference", "bem_bl_validation"}
#: Benchmarks that run `swimenv learn --backend bem` stages into a work folder of the user's
#: (relative to where they are run, never under benchmarks/results/).
WORK_FOLDER_RUNS = {
    "learn_bem_env_check",
    "learn_bem_repro",
    "learn_bem_seeds",
    "learn_bem_threads",
}


#: Benchmarks that write a folder of results: by default under benchmarks/results/local/, the
#: committed folder only when --out names it.
LOCAL_FOLDER_RUNS = {"learn_gait"}


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")
@pytest.mark.parametrize("name", sorted(LOCAL_FOLDER_RUNS))
def test_folder_benchmarks_write_beside_the_committed_folder(name, monkeypatch):
    import importlib

    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    module = importlib.import_module(name)
    out = module.build_parser().parse_args([]).out
    committed = ROOT / "benchmarks" / "results" / out.name
    assert committed.is_dir() and _tracked(committed / f"{name}.json")
    assert out.parent == ROOT / "benchmarks" / "results" / "local" and _git_ignored(out)


def _readme_benchmarks() -> set[str]:
    import re

    text = (ROOT / "README.md").read_text()
    return set(re.findall(r"python\s+benchmarks/(\w+)\.py", text))


def _tracked(path) -> bool:
    import subprocess

    rel = path.resolve().relative_to(ROOT)
    done = subprocess.run(["git", "ls-files", "--error-unmatch", str(rel)], cwd=ROOT,
                          capture_output=True)  # fmt: skip
    return done.returncode == 0


def _git_ignored(path) -> bool:
    import subprocess

    rel = path.resolve().relative_to(ROOT)
    done = subprocess.run(["git", "check-ignore", "-q", str(rel)], cwd=ROOT, capture_output=True)
    return done.returncode == 0


@pytest.mark.skipif(not (ROOT / ".git").exists(), reason="needs the git checkout")
@pytest.mark.parametrize(
    "name",
    sorted(
        {
            "bench_env_speed",
            "plot_wake",
            "bench_bem_presets",
            "bench_training",
            "bench_bem_dask",
            "bench_bem_speed",
            "bench_bem_garrick",
            "bench_bem_kernels",
            "bench_boundary_layer",
            "bem_2d_convergence",
            "bench_first_use",
            "bench_gait_linear",
            "bench_gait_rl",
            "bl_drag_diagnosis",
            "bl_interaction",
            "bench_gait_speed",
            "bench_gait_surrogate",
            "bem_spatial_order",
        }
    ),  # fmt: skip
)
def test_benchmark_reruns_go_beside_the_committed_results(name, monkeypatch):
    import importlib

    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    module = importlib.import_module(name)
    args = module.build_parser().parse_args([])
    out = args.results_file if name == "bench_training" else args.out
    committed = ROOT / "benchmarks" / "results" / out.name
    assert _tracked(committed), f"{name}: expected the committed {committed.name}"
    assert not _tracked(out) and _git_ignored(out), f"{name} writes over {out} by default"
    assert out.parent == ROOT / "benchmarks" / "results" / "local"
    # the explicit flag regenerates the committed one
    flag = "--results-file" if name == "bench_training" else "--out"
    again = module.build_parser().parse_args([flag, str(committed)])
    assert getattr(again, flag[2:].replace("-", "_")) == committed


def test_every_documented_benchmark_is_covered():
    documented = _readme_benchmarks()
    assert {"bench_env_speed", "plot_wake"} <= documented
    covered = {
        "bench_env_speed", "plot_wake", "bench_bem_presets", "bench_training", "bench_bem_dask",
        "bench_bem_speed", "bench_bem_garrick", "bench_bem_kernels", "bench_boundary_layer",
        "bem_2d_convergence", "bench_first_use", "bench_gait_linear", "bench_gait_rl",
        "bl_drag_diagnosis", "bl_interaction", "bench_gait_speed", "bench_gait_surrogate",
        "bem_spatial_order",
    }  # fmt: skip
    others = covered | CASE_FOLDER_RUNS | WORK_FOLDER_RUNS | LOCAL_FOLDER_RUNS
    assert documented <= others, documented - others


@pytest.mark.parametrize("name", sorted(WORK_FOLDER_RUNS))
def test_work_folder_runs_default_to_a_folder_of_the_user(name):
    import re

    text = (ROOT / "benchmarks" / f"{name}.py").read_text()
    default = re.search(r'"--out",\s*default="([^"]+)"', text)
    assert default, f"{name}: no --out default"
    assert (
        "/" not in default.group(1)
        and not (ROOT / "benchmarks" / "results" / default.group(1)).exists()
    )


# ------------------------------------------------------------------ figures
@pytest.fixture(scope="module")
def small_evaluations():
    from agents import FixedGaitAgent
    from training.assess.evaluate import evaluate_targets

    env = gym.make(swimenv.ENV_ID)
    agents = {"ppo": FixedGaitAgent(env, 2.0, 0.3), "random": RandomAgent(env)}
    reordered = {"random": agents["random"], "ppo": agents["ppo"]}
    return {
        n: evaluate_targets(a, {}, targets=[0.2, 0.3][:n], cycles=6, settle=2)
        for n, a in ((1, agents), (2, reordered))
    }


@pytest.mark.parametrize("n_targets", [1, 2])
def test_traces_legend_is_clear_of_the_title(small_evaluations, n_targets):
    from training.assess.figures import traces_figure

    fig = traces_figure(small_evaluations[n_targets])
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    title = fig._suptitle.get_window_extent(renderer)
    legend = fig.legends[0].get_window_extent(renderer)
    assert not legend.overlaps(title)
    box = fig.bbox
    for b in (title, legend):  # nothing cut at the figure's edge
        assert b.x0 >= box.x0 - 1 and b.x1 <= box.x1 + 1 and b.y0 >= box.y0 - 1
        assert b.y1 <= box.y1 + 1


def test_an_agent_has_one_colour_in_every_figure(small_evaluations):
    import json
    from pathlib import Path

    from matplotlib.colors import to_rgba

    from training.assess.figures import AGENT_COLOURS, agent_colour, traces_figure
    from training.common.metrics import REFERENCE
    from training.transfer.report import transfer_figure

    seen: dict[str, set] = {}
    for ev in small_evaluations.values():  # the agents in another order in the second
        for line in traces_figure(ev).axes[0].get_lines():
            if not line.get_label().startswith("_"):
                seen.setdefault(line.get_label(), set()).add(to_rgba(line.get_color()))
    assert set(seen) == {"ppo", "random", "scaling-optimal"}
    for name, colours in seen.items():
        assert colours == {to_rgba(agent_colour(name))}, name
    assert len({to_rgba(c) for c in AGENT_COLOURS.values()}) >= len(AGENT_COLOURS) - 1
    summary = json.loads(
        (Path(__file__).parents[1] / "benchmarks/results/transfer.json").read_text()
    )
    fig = transfer_figure(summary, summary["targets"][1]["target"], "bem-finetuned")
    by_label = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    assert to_rgba(by_label["law optimum"].get_color()) == to_rgba(agent_colour(REFERENCE))
    diamond = next(ln for k, ln in by_label.items() if k.startswith("policy on BEM"))
    assert to_rgba(diamond.get_color()) == to_rgba(agent_colour("bem-finetuned"))
    assert agent_colour("ppo-2") == agent_colour("ppo-2") != agent_colour("ppo")


def test_transfer_figure_names_the_policy_and_preset():
    import json
    from pathlib import Path

    from training.transfer.report import policy_name, transfer_figure

    summary = json.loads(
        (Path(__file__).parents[1] / "benchmarks/results/transfer.json").read_text()
    )
    fig = transfer_figure(summary, summary["targets"][0]["target"])
    title = fig._suptitle.get_text()
    assert policy_name(summary) in title and "rl preset" in title
    assert policy_name({"policy": {"label": "/x/runs/ppo/Run_3/model.zip:ab12:cd34"}}) == (
        "ppo/Run_3"
    )


def test_bem_presets_figure_counts_its_cases_and_keeps_a_sane_axis(monkeypatch):
    import json
    from pathlib import Path

    import numpy as np

    root = Path(__file__).parents[1]
    monkeypatch.syspath_prepend(str(root / "benchmarks"))
    import bench_bem_presets as presets

    result = json.loads((root / "benchmarks/results/bem_presets.json").read_text())
    fig = presets.figure(result)
    n_cases = {len(c["errors"]) for c in result["candidates"].values()}
    fixed = presets.prescribed_speed_cases()
    assert len(n_cases) == 1 and fixed  # every candidate on the same cases, one fixed-U
    n = n_cases.pop()
    speed_ax, power_ax = fig.axes
    assert speed_ax.get_title() == f"cruise speed: {n - len(fixed)} self-propelled check cases"
    assert power_ax.get_title() == f"cruise power: {n} check cases"
    for ax in (speed_ax, power_ax):
        lo, hi = ax.get_ylim()
        assert np.log10(hi / lo) < 5  # not 16 decades for an error of ~1e-14 %
    labels = [h.get_label() for h in speed_ax.get_legend().legend_handles]
    assert any("10 env cycles/s" in lab for lab in labels)
    readme = (root / "README.md").read_text()
    assert f"{n - len(fixed)} self-propelled cases" in readme and f"of the {n}" in readme


def test_study_figures_name_their_preset_and_case_count(monkeypatch, tmp_path):
    from pathlib import Path

    import training.study.fit as fit

    folder = Path(__file__).parents[1] / "benchmarks/results/study_rl"
    titles = []
    monkeypatch.setattr(fit, "atomic_savefig", lambda fig, path: titles.append(fig._suptitle))
    study = fit.fit_sweep(folder, out_dir=tmp_path, plots=True)
    assert len(titles) == 3 and study["resolution"] == ["rl"]
    for t in titles:
        assert f"({study['n_cases']} BEM cases, rl preset)" in t.get_text()
