"""Hostile command lines: numbers, output paths, concurrent writers, checks before work.

Every bad value is refused before any computation with one line naming the argument and
its valid range, choices or cause (exit status 2). Parse-level cases call the parsers
directly; output paths and locks are checked in this process or a short subprocess.
"""

from __future__ import annotations

import errno
import inspect
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from training.cli import build_parser, main
from training.common.io import (
    OutputLockedError,
    OutputPathError,
    atomic_write_text,
    output_lock,
    prepare_output_dir,
)
from training.learning.hyperparameters import ALGO_KEYS, RUN_KEYS, check_hyperparams
from training.learning.train import build_train_parser

ROOT = Path(__file__).resolve().parents[1]

#: (command line, text the one-line error must hold): each is refused at parse time.
HOSTILE_ARGS = [
    # training options (swimenv train and swimenv-train share them)
    ("train --seed -1", "[0, 4294967295]"),
    ("train --eval-freq -5", "--eval-freq"),
    ("train --save-freq -1", "--save-freq"),
    ("train --torch-threads 0", "cores"),
    ("train --torch-threads -4", "cores"),
    ("train --torch-threads 100000", "cores"),
    ("train -n 1e15", "[1, 10000000000]"),
    ("train -n 0", "--n-timesteps"),
    ("train -n 1.5", "integer"),
    ("train --eval-episodes 0", "--eval-episodes"),
    ("train --verbose 7", "[0, 2]"),
    ("train --hyperparams gamma:2", "gamma must be a number in (0, 1]"),
    ("train --hyperparams gamma:nan", "gamma"),
    ("train --hyperparams n_steps:0", "n_steps must be an integer in [1,"),
    ("train --hyperparams batch_size:0", "batch_size must be an integer in [1,"),
    ("train --hyperparams bogus_key:1", "valid keys: batch_size"),
    ("train --hyperparams learning_rate:-1", "learning_rate"),
    ("train --hyperparams learning_rate:lin_x", "unknown schedule"),
    ("train --hyperparams n_envs:0", "n_envs"),
    ("train --hyperparams use_sde:maybe", "true or false"),
    ("train --hyperparams noequals", "key:value"),
    ("train --hyperparams policy:CnnPolicy", "MlpPolicy"),
    ("train --hyperparams policy_kwargs:dict(net_arch=[0])", "layer widths"),
    ("train --hyperparams policy_kwargs:dict(log_std_init=1e9)", "log_std_init"),
    ("train --hyperparams policy_kwargs:__import__('os')", "not allowed"),
    ("train --env-kwargs novalue", "key:value"),
    ("train --runs {file}", "is a file"),
    # learn
    ("learn --n-envs 0", "--n-envs"),
    ("learn --timesteps 1e15", "[1, 10000000000]"),
    ("learn --timesteps -5", "--timesteps"),
    ("learn --backend bem --finetune-timesteps -1", "--finetune-timesteps"),
    ("learn --n-bem-envs 0", "--n-bem-envs"),
    ("learn --seed -3", "--seed"),
    ("learn --aspect-ratio 0", "[1, 1000]"),
    ("learn --lighthill -0.1", "--lighthill"),
    ("learn --n-targets 0", "--n-targets"),
    ("learn --tracking-changes -1", "--tracking-changes"),
    ("learn --cycles 0", "--cycles"),
    ("learn --backend bogus", "invalid choice"),
    ("learn --out {file}", "is a file"),
    # demo
    ("demo --cycles 0", "--cycles"),
    ("demo --cycles -5", "--cycles"),
    ("demo --cycles 100000", "[1, 10000]"),
    ("demo --seed -1", "--seed"),
    ("demo --aspect-ratio nan", "finite"),
    ("demo --aspect-ratio -2", "--aspect-ratio"),
    ("demo --lighthill 0", "--lighthill"),
    ("demo --target-speed -0.2", "--target-speed"),
    ("demo --fixed-frequency inf", "finite"),
    ("demo --fixed-amplitude 3", "--fixed-amplitude"),
    ("demo --out {file}", "is a file"),
    ("demo --out {link}", "symbolic link"),
    # sweep
    ("sweep --aspect-ratio -1", "[1, 1000]"),
    ("sweep --amplitude 0", "--amplitude"),
    ("sweep --frequency -1", "--frequency"),
    ("sweep --lighthill nan", "--lighthill"),
    ("sweep --mass-ratio 0", "--mass-ratio"),
    ("sweep --tol 0", "--tol"),
    ("sweep --tol 2", "--tol"),
    ("sweep --max-cycles 0", "--max-cycles"),
    ("sweep --workers 0", "--workers"),
    ("sweep --workers 100000", "cores"),
    ("sweep --resolution bogus", "invalid choice"),
    ("sweep --steps-per-cycle 2", "[8, 2000]"),
    ("sweep --out {file}", "is a file"),
    # fit-wake
    ("fit-wake --aspect-ratio 2000", "[1, 1000]"),
    ("fit-wake --aspect-ratio 0.5", "[1, 1000]"),
    ("fit-wake --speeds 0", "--speeds"),
    ("fit-wake --cycles 2", "[3, 1000]"),
    ("fit-wake --steps-per-cycle 0", "--steps-per-cycle"),
    ("fit-wake --out {file}", "is a file"),
    # transfer
    ("transfer --cycles 0", "--cycles"),
    ("transfer --targets -1", "--targets"),
    ("transfer --n-targets 0", "--n-targets"),
    ("transfer --settle 0", "--settle"),
    ("transfer --amplitudes 1.95", "(0, 1.9]"),
    ("transfer --cruise-frequency 0", "--cruise-frequency"),
    ("transfer --check-frequency -1", "--check-frequency"),
    ("transfer --tol -1", "--tol"),
    ("transfer --max-cycles 0", "--max-cycles"),
    ("transfer --cruise-settle-cycles -1", "--cruise-settle-cycles"),
    ("transfer --fixed-gait 1 -0.3", "--fixed-gait"),
    ("transfer --timesteps 0", "--timesteps"),
    ("transfer --seed -1", "--seed"),
    ("transfer --out {link}", "symbolic link"),
    # fit
    ("fit --sweep x --out {file}", "is a file"),
    # compare
    ("compare --aspect-ratio -1", "[1, 1000]"),
    ("compare --lighthill 0", "--lighthill"),
    ("compare --frequency 0", "--frequency"),
    ("compare --amplitude 3", "(0, 1.9]"),
    ("compare --tol 0", "--tol"),
    ("compare --max-cycles 0", "--max-cycles"),
    ("compare --out {file}", "is a file"),
]


@pytest.fixture(scope="module")
def parser():
    return build_parser()


@pytest.fixture
def paths(tmp_path):
    file = tmp_path / "a_file"
    file.write_text("x")
    link = tmp_path / "dangling"
    link.symlink_to(tmp_path / "missing")
    return {"file": str(file), "link": str(link)}


@pytest.mark.parametrize(("line", "expected"), HOSTILE_ARGS, ids=[a for a, _ in HOSTILE_ARGS])
def test_hostile_argument_is_a_parse_error_naming_the_range(parser, paths, capsys, line, expected):
    argv = line.format(**paths).split()
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith(f"swimenv {argv[0]}: error: argument")
    assert expected in err


def test_swimenv_train_script_shares_the_checks(capsys):
    with pytest.raises(SystemExit):
        build_train_parser().parse_args(["--torch-threads", "100000"])
    assert "cores" in capsys.readouterr().err


@pytest.mark.parametrize(
    "line",
    ["train --seed 7 -n 1e5 --eval-freq 0 --save-freq 0 --torch-threads 1",
     "train --hyperparams gamma:0.99 n_steps:64 learning_rate:lin_1e-3 clip_range:0.2",
     "train --algo sac --hyperparams ent_coef:auto train_freq:[4,step] gradient_steps:-1",
     "learn --timesteps 2048 --n-envs 8 --backend bem --finetune-timesteps 64 --cycles 10",
     "demo --cycles 500 --seed 3", "sweep --aspect-ratio 1 1000 --tol 1e-4",
     "transfer --targets 0.2 0.3 --cycles 12 --settle 12 --check-frequency 0",
     "fit-wake --aspect-ratio 1 10 --cycles 3"],
)  # fmt: skip
def test_valid_values_still_parse(parser, line):
    parser.parse_args(line.split())


def test_numbers_come_back_typed(parser):
    args = parser.parse_args("train -n 1e5 --seed 4294967295".split())
    assert args.n_timesteps == 100_000 and isinstance(args.n_timesteps, int)
    assert args.seed == 2**32 - 1


# ------------------------------------------------------------------- hyperparameter keys
def test_algo_keys_are_the_sb3_constructor_keywords():
    """The key lists do not drift from SB3: every listed key is a constructor keyword, and
    every keyword a YAML entry could set is listed."""
    import stable_baselines3 as sb3

    set_by_training = {"env", "seed", "device", "verbose", "tensorboard_log", "action_noise",
                       "_init_setup_model", "rollout_buffer_class",
                       "replay_buffer_class"}  # fmt: skip
    for algo, keys in ALGO_KEYS.items():
        params = set(inspect.signature(getattr(sb3, algo.upper())).parameters) - {"self"}
        assert set(keys) == params - set_by_training, algo


@pytest.mark.parametrize(
    ("algo", "entry", "expected"),
    [("sac", {"n_epochs": 3}, "for sac"), ("ppo", {"buffer_size": 10}, "for ppo"),
     ("ppo", {"n_steps": "1e3"}, "expected an integer"), ("sac", {"tau": 0}, "tau"),
     ("td3", {"policy_delay": 0}, "policy_delay"), ("ppo", {"gae_lambda": 1.5}, "gae_lambda"),
     ("sac", {"train_freq": [4, "week"]}, "train_freq"),
     ("ppo", {"n_timesteps": 1e15}, "n_timesteps"),
     ("td3", {"noise_type": "pink"}, "noise_type"), ("ppo", {"use_sde": 1}, "true or false")],
)  # fmt: skip
def test_check_hyperparams_per_algorithm(algo, entry, expected):
    with pytest.raises(ValueError) as exc:
        check_hyperparams(entry, algo)
    assert expected in str(exc.value)


def test_shipped_hyperparameter_files_pass():
    import yaml

    for path in sorted((ROOT / "training" / "hyperparams").glob("*.yml")):
        algo = path.stem.split("_")[0]
        for entry in (yaml.safe_load(path.read_text()) or {}).values():
            check_hyperparams(entry, algo)
    assert set(RUN_KEYS) <= {"n_envs", "n_timesteps", "normalize", "env_kwargs",
                             "noise_type", "noise_std"}  # fmt: skip


def test_train_refuses_a_key_of_another_algorithm_before_any_folder(tmp_path, capsys):
    runs = tmp_path / "runs"
    code = main(["train", "--algo", "sac", "--hyperparams", "n_epochs:3", "--runs", str(runs)])
    assert code == 2
    assert "unknown hyperparameter 'n_epochs' for sac" in capsys.readouterr().err
    assert not any(runs.rglob("config.yml"))


def test_resolution_choices_are_the_solvers_presets():
    from solver.bem import EXTRAPOLATED_PRESETS
    from solver.panel.geometry import RESOLUTIONS
    from training.common.cli import BEM_RESOLUTIONS

    assert set(BEM_RESOLUTIONS) == set(EXTRAPOLATED_PRESETS) | set(RESOLUTIONS)


# ---------------------------------------------------------------------------- output paths
def test_prepare_output_dir_refuses_files_links_and_blocked_parents(tmp_path, paths):
    for bad, cause in ((paths["file"], "is a file"), (paths["link"], "symbolic link"),
                       (f"{paths['file']}/sub", "Not a directory")):  # fmt: skip
        with pytest.raises(OutputPathError) as exc:
            prepare_output_dir(bad)
        assert cause in str(exc.value) and bad in str(exc.value)
        assert "\n" not in str(exc.value)
    made = prepare_output_dir(tmp_path / "a" / "b")
    assert made.is_dir() and list(made.iterdir()) == []  # the probe leaves nothing


def test_prepare_output_dir_numbers_a_kept_folder(tmp_path):
    (tmp_path / "ev").mkdir()
    assert prepare_output_dir(tmp_path / "ev", overwrite=False) == tmp_path / "ev"
    (tmp_path / "ev" / "evaluation.json").write_text("{}")
    assert prepare_output_dir(tmp_path / "ev", overwrite=False) == tmp_path / "ev_2"
    assert prepare_output_dir(tmp_path / "ev", overwrite=True) == tmp_path / "ev"


@pytest.fixture
def read_only_dir(tmp_path):
    """A folder nobody can write: a read-only tmpfs for root (permissions do not stop
    root), mode 0o555 for anyone else; skipped where neither can be made."""
    folder = tmp_path / "ro"
    folder.mkdir()
    if os.geteuid() != 0:
        folder.chmod(0o555)
        yield folder
        folder.chmod(0o755)
        return
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(folder)],
                          capture_output=True, check=False)  # fmt: skip
    if done.returncode != 0:
        pytest.skip("root without mount rights: no read-only folder to try")
    try:
        yield folder
    finally:
        subprocess.run(["umount", str(folder)], check=False)


def test_read_only_output_is_one_line_before_any_work(read_only_dir, capsys):
    out = read_only_dir / "demo"
    assert main(["demo", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and str(out) in err
    assert "Read-only file system" in err or "Permission denied" in err


_FSIZE = textwrap.dedent(
    """
    import resource, sys
    from training.cli import run_command
    from training.common.io import atomic_write_text, prepare_output_dir
    resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), int(sys.argv[1])))
    def job(out):
        prepare_output_dir(out)
        print("probe passed", flush=True)
        atomic_write_text(out + "/big.txt", "x" * 100_000)
    sys.exit(run_command("swimenv demo", job, sys.argv[2]))
    """
)


@pytest.mark.parametrize(("limit", "probe"), [(1024, False), (20_000, True)])
def test_full_or_size_limited_destination_is_one_line_nothing_half_written(tmp_path, limit, probe):
    """``ulimit -f`` stands for a full disk: a tiny limit fails the probe before the work,
    a larger one the real write, which leaves neither a partial file nor a temporary."""
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-c", _FSIZE, str(limit), str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2, done.stderr
    err = done.stderr.strip()
    assert err.count("\n") == 0 and "File too large" in err and str(out) in err
    assert ("probe passed" in done.stdout) == probe
    assert list(out.iterdir()) == []


def test_write_errors_of_a_destination_become_one_line(tmp_path, monkeypatch, capsys):
    from training.cli import run_command

    def full(_args):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "x.png"))

    assert run_command("swimenv fit", full, None) == 2
    assert capsys.readouterr().err.strip() == (
        f"swimenv fit: error: No space left on device: {tmp_path / 'x.png'}"
    )

    def bug(_args):
        raise OSError(errno.ECONNREFUSED, "refused")

    with pytest.raises(ConnectionRefusedError):  # not a destination's fault: a traceback
        run_command("swimenv fit", bug, None)


# -------------------------------------------------------------------------------- locks
_HOLDER = textwrap.dedent(
    """
    import sys, time
    from training.common.io import output_lock
    with output_lock(sys.argv[1], "test holder"):
        print("locked", flush=True)
        time.sleep(60)
    """
)


@pytest.fixture
def held(tmp_path):
    """A folder whose lock another live process holds; yields (folder, its pid)."""
    folder = tmp_path / "study"
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(folder)], cwd=ROOT,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert proc.stdout.readline().strip() == "locked"
        yield folder, proc.pid
    finally:
        proc.kill()
        proc.wait()


def test_second_writer_gets_an_error_naming_the_holder(held):
    folder, pid = held
    with pytest.raises(OutputLockedError) as exc:
        with output_lock(folder):
            pass
    assert str(folder) in str(exc.value) and f"process {pid}" in str(exc.value)


def test_second_sweep_into_a_locked_folder_is_refused_before_any_case(held, capsys):
    folder, pid = held
    argv = ["sweep", "--backend", "surrogate", "--aspect-ratio", "2", "--amplitude", "0.3",
            "--frequency", "1", "--lighthill", "0.1", "--out", str(folder)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert f"process {pid}" in err and str(folder) in err and err.count("\n") == 0
    assert not (folder / "sweep.json").exists()


def test_lock_of_a_dead_process_is_taken_over(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / ".swimenv.lock").write_text(f"{dead.stdout.strip()} somehost\n")
    with output_lock(folder) as got:
        assert (got / ".swimenv.lock").read_text().split()[0] == str(os.getpid())
        with pytest.raises(OutputLockedError):  # a second writer in this process too
            with output_lock(folder):
                pass
    assert not (folder / ".swimenv.lock").exists()
    with output_lock(folder):  # released: free again
        atomic_write_text(folder / "x.txt", "ok")


# ------------------------------------------------------------------ checks before the work
@pytest.mark.parametrize(
    ("argv", "expected"),
    [(["learn", "--backend", "bem", "--aspect-ratio", "20"], "wake-memory data missing"),
     (["learn", "--coefficients", "nope"], "unknown coefficient set"),
     (["transfer", "--settle", "40"], "--settle (40) must be at most --cycles (30)"),
     (["transfer", "--targets", "5"], "outside the cruise speeds"),
     (["transfer", "no_such_run"], "no such run folder"),
     (["sweep", "--backend", "bem", "--amplitude", "1.95"], "(0, 1.9]"),
     (["sweep", "--backend", "bem", "--mass-ratio", "0.05"], "mass_ratio"),
     (["sweep", "--steps-per-cycle", "30"], "steps_per_cycle=20 only"),
     (["fit-wake", "--steps-per-cycle", "30"], "steps_per_cycle=20 only"),
     (["compare", "--steps-per-cycle", "30"], "steps_per_cycle=20 only"),
     (["fit-wake", "--responses", "no_such.json"], "no such responses file"),
     (["fit", "--sweep", "no_such_sweep"], "no such sweep folder"),
     (["fit", "--sweep", ".", "--name", "../escape"], "a file name")],
)  # fmt: skip
def test_refused_before_any_work_and_no_output_made(tmp_path, capsys, argv, expected):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert expected in err and err.count("\n") == 0
    assert not out.exists()


def test_demo_honours_cycles_beyond_the_env_limit(tmp_path):
    from training.assess.demo import run_demo

    result = run_demo(tmp_path / "demo", cycles=230)
    assert result["cycles"] == 230
    with pytest.raises(ValueError, match="cycles"):
        run_demo(tmp_path / "demo2", cycles=0)
    assert not (tmp_path / "demo2").exists()


def test_sweep_api_checks_inputs_before_any_case(tmp_path):
    from training.study.sweep import Case, run_sweep

    with pytest.raises(ValueError, match=r"aspect_ratio must lie in \[1, 1000\]"):
        run_sweep([Case(-1.0, 0.3, 1.0, 0.1)], tmp_path / "s", backend="surrogate")
    with pytest.raises(ValueError, match="tol"):
        run_sweep([Case(2.0, 0.3, 1.0, 0.1)], tmp_path / "s", backend="surrogate", tol=0)
    assert not (tmp_path / "s").exists()


def test_fit_wake_api_checks_inputs_before_the_bem(tmp_path):
    from training.study.fit_wake import fit_wake

    with pytest.raises(ValueError, match=r"\[1, 1000\]"):
        fit_wake([2000.0], tmp_path / "fw")
    with pytest.raises(ValueError, match="cycles"):
        fit_wake([2.0], tmp_path / "fw", cycles=1)
    assert not (tmp_path / "fw").exists()


# ------------------------------------------------------------------------- numba's cache
def test_read_only_install_falls_back_to_a_temporary_numba_cache(tmp_path):
    """A copy of ``solver`` whose ``__pycache__`` cannot be made (a file stands there) and
    a user cache folder that cannot be made (under /proc): numba alone refuses to
    decorate ("no locator available"); with the fallback the import works, says so in one
    line, and the kernels compile and cache in a temporary folder."""
    shutil.copytree(ROOT / "solver", tmp_path / "solver",
                    ignore=shutil.ignore_patterns("__pycache__", "data"))  # fmt: skip
    shutil.copytree(ROOT / "solver" / "data", tmp_path / "solver" / "data")
    for init in (tmp_path / "solver").rglob("__init__.py"):
        (init.parent / "__pycache__").write_text("")  # no folder can be made here
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(tmp_path), XDG_CACHE_HOME="/proc/no_cache_here",
               PYTHONDONTWRITEBYTECODE="1", TMPDIR=str(tmp), NUMBA_NUM_THREADS="1")  # fmt: skip
    code = "import solver.nondim as n; print(n.__file__); print(n.planform_area(2.0, 0.1))"
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines()[0].startswith(str(tmp_path))
    warning = [line for line in done.stderr.splitlines() if "numba" in line]
    assert len(warning) == 1 and "swimenv: warning:" in warning[0]
    assert any(tmp.glob("swimenv-numba-cache-*"))


def test_a_file_system_without_locks_warns_and_goes_on(tmp_path, monkeypatch, capsys):
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with output_lock(tmp_path / "nfs") as folder:
        atomic_write_text(folder / "x.txt", "ok")
    assert "cannot be locked (No locks available)" in capsys.readouterr().err
    assert (tmp_path / "nfs" / "x.txt").read_text() == "ok"


def test_sweep_to_an_unreachable_scheduler_is_one_error_before_any_file(tmp_path):
    import dask

    from training.study.sweep import Case, run_sweep

    out = tmp_path / "s"
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        with pytest.raises(ValueError, match="cannot reach the dask scheduler tcp://127.0.0.1:9"):
            run_sweep([Case(2.0, 0.3, 1.0, 0.1)], out, backend="surrogate",
                      scheduler="tcp://127.0.0.1:9")  # fmt: skip
    assert list(out.iterdir()) == []


def test_sweep_to_a_silent_server_is_one_error_within_its_timeout(tmp_path, monkeypatch):
    import socket
    import time

    import training.study.sweep
    from training.study.sweep import Case, run_sweep

    sock = socket.socket()  # accepts (the kernel's backlog) and never answers
    sock.bind(("127.0.0.1", 0))
    sock.listen(16)
    address = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    monkeypatch.setattr(training.study.sweep, "SCHEDULER_TIMEOUT_S", 1.0)
    out = tmp_path / "s"
    start = time.monotonic()
    try:
        with pytest.raises(ValueError, match="cannot reach the dask scheduler"):
            run_sweep([Case(2.0, 0.3, 1.0, 0.1)], out, backend="surrogate", scheduler=address)
    finally:
        sock.close()
    assert time.monotonic() - start < 30  # bounded (was: blocked for ever)
    assert list(out.iterdir()) == []


def test_a_write_error_without_a_file_name_names_the_output_folder(capsys):
    import argparse
    import errno

    from training.cli import run_command

    def fails(args):  # what TensorBoard's writer raises past `ulimit -f`: no file name
        raise OSError(errno.EFBIG, "File too large")

    args = argparse.Namespace(resume=None, runs="my_runs")
    assert run_command("swimenv-train", fails, args) == 2
    err = capsys.readouterr().err.strip()
    assert err == "swimenv-train: error: [Errno 27] File too large (while writing under my_runs)"
