"""First use: the compile notice, the ``swimenv compile`` step, the split integrator.

A fresh install compiles each numba kernel at its first use: a one-line notice must show
while a project kernel compiles for more than ``DELAY_S`` and never on a warm cache; the
integrator's laws, called instead of inlined on its rare paths to cut the compile, must
give the same bits as the inlined ones.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from numba.core import event

from solver import compile_notice
from solver.surrogate.integrator import net_force, net_force_call, power, power_call
from solver.surrogate.model import SurrogateModel

ROOT = Path(__file__).resolve().parent.parent


def _fake_compile(qualname: str, seconds: float) -> None:
    """Fire numba's compile event for a function named ``qualname`` lasting ``seconds``."""
    module, _, name = qualname.rpartition(".")
    func = SimpleNamespace(__module__=module, __qualname__=name)
    with event.trigger_event("numba:compile", data={"dispatcher": SimpleNamespace(py_func=func)}):
        time.sleep(seconds)


class _Err:
    """What the notice wrote to (pytest's captured, not a terminal) stderr."""

    def __init__(self, capsys) -> None:
        self.capsys = capsys

    def getvalue(self) -> str:
        return self.capsys.readouterr().err


@pytest.fixture
def stderr(monkeypatch, capsys):
    """The captured stderr and a short notice delay."""
    monkeypatch.setattr(compile_notice, "DELAY_S", 0.05)
    monkeypatch.delenv("SWIMENV_COMPILE_NOTICE", raising=False)
    return _Err(capsys)


def test_a_long_compile_shows_one_line_with_its_duration(stderr):
    _fake_compile("swimenv.envs.kernels._fused_parallel", 0.3)
    text = stderr.getvalue()
    assert text.count("\n") == 1 and text.endswith(" s\n")
    assert text.startswith("swimenv: compiling the parallel surrogate step kernel (first use, ~")
    assert "cached afterwards" in text and "done in" in text


def test_a_short_compile_and_foreign_functions_show_nothing(stderr):
    _fake_compile("solver.surrogate.model.one_cycle", 0.0)  # ends before the delay
    _fake_compile("numba.np.arrayobj.impl", 0.3)  # numba's own helpers are not announced
    assert stderr.getvalue() == ""


def test_nested_compiles_are_one_notice_named_by_the_outer_kernel(stderr):
    module, _, name = "swimenv.envs.kernels._fused_serial".rpartition(".")
    outer = SimpleNamespace(py_func=SimpleNamespace(__module__=module, __qualname__=name))
    with event.trigger_event("numba:compile", data={"dispatcher": outer}):
        _fake_compile("solver.surrogate.model.one_cycle", 0.2)
        time.sleep(0.1)
    lines = stderr.getvalue().splitlines()
    assert len(lines) == 1 and "the surrogate step kernel" in lines[0]


def test_a_group_makes_several_kernels_one_notice(stderr):
    with compile_notice.compile_group("the panel method's kernels", 30):
        for _ in range(3):
            _fake_compile("solver.panel.kernels._matrices", 0.1)
            time.sleep(0.05)  # Python work between the kernels
    lines = stderr.getvalue().splitlines()
    assert len(lines) == 1 and "the panel method's kernels (first use, ~30 s" in lines[0]


def test_a_group_without_compiles_shows_nothing(stderr):
    with compile_notice.compile_group("the panel method's kernels", 30):
        time.sleep(0.1)
    assert stderr.getvalue() == ""


@pytest.mark.parametrize("how", ["env", "muted"])
def test_the_notice_can_be_silenced_and_still_counts(stderr, monkeypatch, how):
    before = compile_notice.seconds_compiling()
    if how == "env":
        monkeypatch.setenv("SWIMENV_COMPILE_NOTICE", "0")
        _fake_compile("solver.surrogate.model.one_cycle", 0.2)
    else:
        with compile_notice.muted():
            _fake_compile("solver.surrogate.model.one_cycle", 0.2)
    assert stderr.getvalue() == ""
    assert compile_notice.seconds_compiling() - before >= 0.2


def test_a_broken_stderr_does_not_break_the_compile(monkeypatch):
    class Closed(io.StringIO):
        def write(self, text):
            raise ValueError("I/O operation on closed file")

    monkeypatch.setattr(compile_notice, "_stream", Closed)
    monkeypatch.setattr(compile_notice, "DELAY_S", 0.01)
    before = compile_notice.seconds_compiling()
    _fake_compile("solver.surrogate.model.one_cycle", 0.1)  # no exception
    assert compile_notice.seconds_compiling() > before


def test_the_called_laws_give_the_inlined_laws_bits():
    model = SurrogateModel(2.0, 0.1, mass_ratio=0.5)
    p, c, psi, gtab, w_max = model._p, model._c, model._psi, model._gtab, model._w_max
    rng = np.random.default_rng(0)
    for u, f, a in zip(
        np.r_[0.0, -0.1, 1e-12, rng.uniform(0, 3, 40)],
        np.r_[1.0, 1.0, 0.5, rng.uniform(0.2, 4, 40)],
        np.r_[0.4, 0.4, 1.9, rng.uniform(0.05, 2, 40)],
        strict=True,
    ):
        assert net_force_call(u, f, a, p, c, psi, w_max) == net_force(u, f, a, p, c, psi, w_max)
        assert power_call(u, f, a, p, c, gtab) == power(u, f, a, p, c, gtab)


def _python(code: str, cache: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "NUMBA_NUM_THREADS": "2"}
    env.pop("SWIMENV_COMPILE_NOTICE", None)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
        timeout=timeout, check=True,
    )  # fmt: skip


def test_importing_the_package_compiles_nothing(tmp_path):
    code = (
        "import swimenv, swimenv.envs.kernels, swimenv.envs.vector, solver.bem\n"
        "from solver import compile_notice\n"
        "print(compile_notice.seconds_compiling())"
    )
    proc = _python(code, tmp_path)
    assert float(proc.stdout.split()[-1]) == 0.0
    assert "swimenv: compiling" not in proc.stderr


def test_the_compile_command_is_registered():
    from training.cli import build_parser

    args = build_parser().parse_args(["compile", "--no-bem", "--quiet"])
    assert args.command == "compile" and args.no_bem and args.quiet


_FIRST_STEP = """
import json, gymnasium as gym, numpy as np
from numba.core import event
import swimenv
from solver import compile_notice
counts = {}
class Count(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        counts[f.__qualname__] = counts.get(f.__qualname__, 0) + 1
    def on_end(self, ev):
        pass
event.register("numba:compile", Count())
env = gym.make_vec(swimenv.ENV_ID, num_envs=1024)
env.reset(seed=0)
env.step(np.zeros((1024, 2), dtype=np.float32))
env.step(np.zeros((1024, 2), dtype=np.float32))
print(json.dumps({"seconds": compile_notice.seconds_compiling(), "counts": counts}))
"""


@pytest.mark.slow
def test_a_fresh_cache_shows_the_notice_and_a_warm_one_does_not(tmp_path):
    """The README's vector env on an empty cache (a fresh install): the notice shows, the
    cycle integrator compiles once for both kernels; the second run loads everything."""
    cold = _python(_FIRST_STEP, tmp_path)
    result = json.loads(cold.stdout.splitlines()[-1])
    assert "swimenv: compiling the parallel surrogate step kernel" in cold.stderr
    assert result["seconds"] > 0.0
    assert result["counts"]["one_cycle"] == 1  # not once more for the threaded index
    warm = _python(_FIRST_STEP, tmp_path)
    again = json.loads(warm.stdout.splitlines()[-1])
    assert "swimenv: compiling" not in warm.stderr
    assert again == {"seconds": 0.0, "counts": {}}


@pytest.mark.slow
def test_the_compile_command_leaves_nothing_to_compile(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    cmd = [sys.executable, "-m", "training.cli", "compile", "--no-bem", "--quiet"]
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, timeout=900)
    code = (
        "import gymnasium as gym, swimenv\n"
        "from solver import compile_notice\n"
        "env = gym.make(swimenv.ENV_ID); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "venv = gym.make_vec(swimenv.ENV_ID, num_envs=1024); venv.reset(seed=0)\n"
        "venv.step(venv.action_space.sample()); venv.step(venv.action_space.sample())\n"
        "print(compile_notice.seconds_compiling())"
    )
    proc = _python(code, tmp_path)
    assert float(proc.stdout.split()[-1]) == 0.0
    assert "swimenv: compiling" not in proc.stderr


def test_the_readme_quotes_the_committed_first_use_figures():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_first_use import RESULTS, readme_text

    doc = json.loads(RESULTS.read_text())
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert readme_text(doc) in readme
    stages = doc["stages"]
    for name in ("single", "vector", "bem"):  # the notice showed cold and never warm
        assert stages[name]["cold"]["notice_shown"] and not stages[name]["warm"]["notice_shown"]
    assert stages["import"]["cold"]["compiling_s"] == 0.0  # importing compiles nothing
