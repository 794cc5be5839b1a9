"""DaskVecEnv never hangs: a stopped worker (SIGSTOP, during a step or between steps) ends its
sub-env's episode as a timed-out failure, an address that answers TCP but is no scheduler is
refused within ``connect_timeout``, and a closed env refuses every call at once."""

from __future__ import annotations

import os
import signal
import socket
import threading
import time

import numpy as np
import pytest

from swimenv import dask_vec
from swimenv.dask_vec import DaskVecEnv, local_cluster

distributed = pytest.importorskip("distributed")

SURROGATE = dict(target_speed=0.2)
BEM = dict(backend="bem", resolution="coarse", steps_per_cycle=8, target_speed=0.2)
#: Bounds that turn a hang into a failure (far above what each call needs).
HANG_S = 90.0


def _within(function, seconds: float = HANG_S):
    """``function()``'s result, or a test failure if it has not returned in ``seconds``
    (a hang would otherwise hold the test run for ever)."""
    out: dict = {}

    def run():
        try:
            out["value"] = function()
        except BaseException as exc:  # handed back to the test
            out["error"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"still blocked after {seconds} s"
    if "error" in out:
        raise out["error"]
    return out["value"]


@pytest.fixture(scope="module")
def client():
    cluster = local_cluster(2)
    with distributed.Client(cluster, direct_to_workers=True) as c:
        yield c
    cluster.close()


class _Stopped:
    """SIGSTOP the worker at ``address`` (SIGCONT on exit, so that the cluster closes)."""

    def __init__(self, client, address: str) -> None:
        self.pid = client.run(os.getpid)[address]

    def __enter__(self):
        os.kill(self.pid, signal.SIGSTOP)
        return self

    def __exit__(self, *exc) -> None:
        os.kill(self.pid, signal.SIGCONT)


def _check_timed_out(venv, infos, dones, rewards, stuck: str, last_obs) -> None:
    assert dones.tolist() == [True, False], [info["failure"] for info in infos]
    assert rewards[0] == venv.failure_reward
    failure = infos[0]["failure"]
    limit = f"step_timeout={venv.step_timeout:g} s"
    assert stuck in failure and "timed out" in failure and limit in failure
    np.testing.assert_array_equal(infos[0]["terminal_observation"], last_obs[0])
    assert infos[1]["failure"] is None
    assert stuck not in venv.addresses  # the stuck actor abandoned, a fresh one elsewhere
    assert venv.worker_failures == [f"sub-env 0: {failure}"]


@pytest.mark.parametrize("kwargs", [SURROGATE], ids=["surrogate"])
def test_a_worker_stopped_between_steps_times_out(client, monkeypatch, kwargs):
    monkeypatch.setattr(dask_vec, "_POLL_S", 0.05)
    venv = DaskVecEnv(2, client=client, step_timeout=2, respawn_wait=0.5, **kwargs)
    try:
        venv.seed(1)
        venv.reset()
        last_obs = venv.step(np.zeros((2, 2), np.float32))[0]
        stuck = venv.addresses[0]
        with _Stopped(client, stuck):
            obs, rewards, dones, infos = _within(lambda: venv.step(np.zeros((2, 2), np.float32)))
            _check_timed_out(venv, infos, dones, rewards, stuck, last_obs)
            for _ in range(3):  # training goes on, on the live worker
                obs, rewards, dones, infos = _within(lambda: venv.step(np.zeros((2, 2))))
                assert not dones.any() and np.isfinite(rewards).all()
            assert stuck not in venv._live_workers()
        # continued, the worker answers the abandoned call and takes sub-envs again
        _within(lambda: _until(lambda: stuck in venv._live_workers()), 30)
        _within(venv.close, 30)
    finally:
        venv.close()


def _until(condition) -> None:
    while not condition():
        time.sleep(0.05)


def test_a_worker_stopped_during_a_bem_step_times_out(client, monkeypatch):
    monkeypatch.setattr(dask_vec, "_POLL_S", 0.05)
    # a timeout well above a coarse BEM cycle on loaded cores, so the running one finishes
    venv = DaskVecEnv(2, client=client, step_timeout=10, respawn_wait=0.5, **BEM)
    try:
        venv.seed(1)
        venv.reset()
        last_obs = venv.step(np.zeros((2, 2), np.float32))[0]
        stuck = venv.addresses[0]
        venv.step_async(np.zeros((2, 2), np.float32))  # the call in flight, then the stop
        with _Stopped(client, stuck):
            obs, rewards, dones, infos = _within(venv.step_wait)
            _check_timed_out(venv, infos, dones, rewards, stuck, last_obs)
            obs, rewards, dones, infos = _within(lambda: venv.step(np.zeros((2, 2))))
            assert not dones.any() and all(info["failure"] is None for info in infos)
    finally:
        venv.close()


def test_a_closed_env_refuses_every_call_at_once(client, monkeypatch):
    venv = DaskVecEnv(1, client=client, **SURROGATE)
    venv.reset()
    venv.close()

    def no_call(*args):
        raise AssertionError("a closed env contacted an actor")

    monkeypatch.setattr(venv, "_send", no_call)
    calls = [venv.reset, lambda: venv.step(np.zeros((1, 2))), venv.step_wait,
             lambda: venv.step_async(np.zeros((1, 2))), lambda: venv.get_attr("spec"),
             lambda: venv.set_attr("x", 1), lambda: venv.env_method("reset"),
             lambda: venv.env_is_wrapped(object)]  # fmt: skip
    for call in calls:
        with pytest.raises(RuntimeError, match="closed"):
            call()
    venv.close()  # twice is fine


# ------------------------------------------------------------------ not a scheduler
def _server(kind: str):
    """A local TCP server that accepts and then never answers (``tarpit``), answers like a
    web server and keeps the connection (``http``), or sends bytes and closes (``junk``)."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(16)
    held = []

    def serve():
        while True:
            try:
                conn, _ = sock.accept()
            except OSError:
                return
            held.append(conn)
            if kind == "http":
                conn.recv(4096)
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            elif kind == "junk":
                conn.sendall(b"\x00" * 8 + b"hello" * 20)
                conn.close()

    threading.Thread(target=serve, daemon=True).start()
    return sock, f"tcp://127.0.0.1:{sock.getsockname()[1]}"


@pytest.mark.parametrize("kind", ["tarpit", "http", "junk"])
def test_connect_timeout_holds_for_an_address_that_is_no_scheduler(kind):
    sock, address = _server(kind)
    try:
        with pytest.raises(ConnectionError) as err:
            _within(lambda: DaskVecEnv(1, scheduler=address, connect_timeout=1), 30)
        message = str(err.value)
        assert address in message and "dask scheduler" in message and "LocalCluster" in message
    finally:
        sock.close()


def test_a_real_scheduler_passes_the_probe():
    from swimenv.dask_vec import probe_scheduler

    with local_cluster(1) as cluster:
        address = cluster.scheduler_address
        assert probe_scheduler(address, 5)["type"] == "Scheduler"
        venv = _within(lambda: DaskVecEnv(1, scheduler=address, connect_timeout=5, **SURROGATE))
        try:
            assert venv.reset().shape == (1, 6)
        finally:
            venv.close()


NAMES = ["step_timeout", "connect_timeout", "worker_timeout", "respawn_wait", "respawn_timeout"]
BAD_SECONDS = [0, -1, float("nan"), float("inf"), "5", True, [1]]
#: (keyword, value): every limit takes a positive finite number; None only step_timeout
CASES = [(n, v) for n in NAMES for v in BAD_SECONDS] + [(n, None) for n in NAMES[1:]]


@pytest.mark.parametrize(("name", "value"), CASES, ids=[f"{n}={v!r}" for n, v in CASES])
def test_time_limits_are_validated_before_any_connection(name, value):
    with pytest.raises(ValueError, match=name):
        DaskVecEnv(1, scheduler="tcp://127.0.0.1:1", **{name: value})
