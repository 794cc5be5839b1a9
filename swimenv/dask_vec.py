"""Stable-Baselines3 ``VecEnv`` whose sub-envs are dask actors, one per worker where possible.

Each sub-env is a ``gym.make("swimenv/PitchingSwimmer-v0", **env_kwargs)`` living in a
dask actor, so the BEM backend (one cycle ~0.1 s on one core) scales over the cores of a
machine or the workers of a cluster. ``step_async`` sends every action at once (one actor
call per sub-env), ``step_wait`` gathers them; a finished sub-env is reset inside the same
step (SB3's convention: ``infos[i]["terminal_observation"]``). A sub-env whose worker
dies ends its episode as a failure (``infos[i]["failure"]`` names the worker and the
error; reward: the env's failure reward) and continues in a fresh actor on a live worker.
A sub-env whose call does not come back within ``step_timeout`` seconds (a stopped or
hung worker, whether it stopped during the step or between steps) is treated the same
way: ``infos[i]["failure"]`` says it timed out, its actor is abandoned, the worker is no
longer given sub-envs, and a fresh actor starts on another worker. Connecting to
``scheduler`` is bounded by ``connect_timeout`` even when the address answers TCP but is
no dask scheduler (a silent server, a web server), and a closed env refuses every call
at once.

    from swimenv.dask_vec import DaskVecEnv
    venv = DaskVecEnv(4, backend="bem")                         # own LocalCluster
    venv = DaskVecEnv(64, scheduler="tcp://head:8786", backend="bem")  # existing cluster
    model = PPO("MlpPolicy", venv)

Workers run numba with one thread: parallelism is one env per worker, and extra kernel
threads on busy cores idle-wait (see ``training.study.sweep``). The LocalCluster's workers get
``NUMBA_NUM_THREADS=1`` (:data:`WORKER_ENV`); start external workers with it too
(``NUMBA_NUM_THREADS=1 dask worker ADDRESS --nthreads 1``).
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
import uuid
from collections import Counter
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from swimenv import MAX_EPISODE_STEPS
from swimenv.dask_actor import SubEnv as _SubEnv
from swimenv.dask_cluster import WORKER_ENV, local_cluster, probe_scheduler, seconds
from swimenv.envs.task import FAILURE_KEY, INFO_KEYS, as_actions

__all__ = [
    "STEP_TIMEOUT_S",
    "WORKER_ENV",
    "DaskVecEnv",
    "local_cluster",
    "make_dask_vec_env",
    "probe_scheduler",
]

log = logging.getLogger(__name__)

#: How often a wait for an actor checks that the actor still exists [s].
_POLL_S = 1.0
#: How long fetching the value of a call that has come back may take [s].
_DONE_FETCH_S = 30.0
#: The default ``step_timeout`` [s]: far above a BEM cycle (0.1 s at the rl preset, seconds
#: at the finest) and above a worker's first-cycle kernel compile (~1.5 min on 2 loaded
#: cores), far below "for ever".
STEP_TIMEOUT_S = 300.0
#: How long :meth:`DaskVecEnv.close` waits for all the actors' ``close`` together [s].
_CLOSE_WAIT_S = 5.0


class _WorkerLost(Exception):
    """An actor's worker died or stopped answering (the message says which and why)."""


class _TimedOut(_WorkerLost):
    """An actor's call did not come back within the step timeout (a stopped or hung
    worker): its actor is abandoned, and its worker given no more sub-envs."""


class DaskVecEnv(VecEnv):
    """SB3 vectorised env of ``num_envs`` pitching swimmers, each in a dask actor.

    Keywords other than the ones below are those of ``swimenv/PitchingSwimmer-v0``
    (``backend="bem"`` ...). By default a :func:`local_cluster` of
    ``min(num_envs, os.cpu_count())`` workers (``n_workers``) is started and closed with
    the env; ``scheduler`` attaches to a running scheduler instead (ConnectionError if it
    does not answer within ``connect_timeout`` s) and ``client`` uses a given
    ``distributed.Client`` (give it ``direct_to_workers=True``: otherwise every call goes
    through the scheduler). Sub-envs are spread over the workers, one per worker where
    there are enough. ``max_episode_steps`` truncates episodes (None: never). A dead
    worker's sub-env is replaced on a live one; ``respawn_wait`` s are given to a
    restarting worker, ``respawn_timeout`` s to find any. A call (step, reset, attribute)
    that has not come back ``step_timeout`` s (default :data:`STEP_TIMEOUT_S`; None: wait
    for ever) after it was sent ends that sub-env's episode as a failure like a dead
    worker's, its actor abandoned on a worker given no more sub-envs (until that call
    comes back after all: a slow worker, not a stopped one). ``infos[i]`` has the
    env's info keys as floats and ``failure`` (None or why the episode ended), like
    :class:`swimenv.sb3.SwimmerVecEnv`. After :meth:`close` every call is a RuntimeError.
    """

    def __init__(
        self,
        num_envs: int = 2,
        *,
        scheduler: str | None = None,
        client: Any = None,
        n_workers: int | None = None,
        max_episode_steps: int | None = MAX_EPISODE_STEPS,
        connect_timeout: float = 10.0,
        worker_timeout: float = 60.0,
        respawn_wait: float = 10.0,
        respawn_timeout: float = 60.0,
        step_timeout: float | None = STEP_TIMEOUT_S,
        **env_kwargs: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if scheduler is not None and client is not None:
            raise ValueError("pass scheduler or client, not both")
        connect_timeout = seconds(connect_timeout, "connect_timeout")
        worker_timeout = seconds(worker_timeout, "worker_timeout")
        self.respawn_wait = seconds(respawn_wait, "respawn_wait")
        self.respawn_timeout = seconds(respawn_timeout, "respawn_timeout")
        self.step_timeout = seconds(step_timeout, "step_timeout", allow_none=True)
        self.env_kwargs, self.max_episode_steps = dict(env_kwargs), max_episode_steps
        # workers whose calls timed out (address -> that call): given no sub-envs until the
        # call comes back after all (a slow worker, not a stopped one)
        self._stuck: dict[str, Any] = {}
        self._sent_at = time.monotonic()
        self.cluster, self.closed = None, False
        self.client, self._own_client = self._connect(
            num_envs, scheduler, client, n_workers, connect_timeout
        )
        self.worker_failures: list[str] = []  # every worker loss, in order
        self._handles: list[Any] = [None] * num_envs
        self._actors: list[Any] = [None] * num_envs
        self._pending: list[Any] | None = None
        self._respawn_rng = np.random.default_rng()
        try:
            try:
                self.client.wait_for_workers(n_workers or 1, timeout=worker_timeout)
            except TimeoutError as exc:
                where = scheduler or "the cluster"
                raise TimeoutError(
                    f"no {n_workers or 1} dask worker(s) joined {where} within {worker_timeout}"
                    f" s: start workers (`NUMBA_NUM_THREADS=1 dask worker {where} --nthreads 1`)"
                ) from exc
            live = self._live_workers()
            self._n_live = len(live)
            # no timeout: after a code change the first actor compiles the kernels (minutes)
            workers = [live[i % len(live)] for i in range(num_envs)]
            self._start(list(range(num_envs)), workers, None, warm_up=True)
            self._sent_at = time.monotonic()
            spec = self._unwrap(0, self._wait(0, self._actors[0].describe()))
        except BaseException:
            self.close()
            raise
        self.failure_reward: float = spec["failure_reward"]
        self.worker_numba_threads: int = spec["numba_threads"]
        #: The numeric info keys of every step (INFO_KEYS, then the gait's shape parameters).
        self.info_keys: tuple[str, ...] = (*INFO_KEYS, *spec.get("shape_names", ()))
        self._last_obs = np.zeros((num_envs, *spec["observation_space"].shape), np.float32)
        super().__init__(num_envs, spec["observation_space"], spec["action_space"])

    # ---------------------------------------------------------------- cluster and actors
    def _connect(self, num_envs, scheduler, client, n_workers, timeout):
        from dask.distributed import Client

        if client is not None:
            return client, False
        if scheduler is None:
            self.cluster = local_cluster(n_workers or min(num_envs, os.cpu_count() or 1))
            return Client(self.cluster, direct_to_workers=True), True
        hint = (
            f"Start one (`dask scheduler`, then workers with `NUMBA_NUM_THREADS=1 dask "
            f"worker {scheduler} --nthreads 1`), check the address, or leave scheduler=None "
            "to start a LocalCluster"
        )
        start = time.monotonic()
        from distributed.comm.addressing import parse_address

        try:
            scheme = parse_address(scheduler)[0]
        except (ValueError, TypeError) as exc:
            raise ValueError(f"scheduler {scheduler!r} is not a dask address: {exc}") from None
        if scheme == "tcp":  # the bounded probe first (other schemes need their security)
            try:
                probe_scheduler(scheduler, timeout)
            except ConnectionError as exc:
                raise ConnectionError(f"{exc}. {hint}") from None
        left = max(timeout - (time.monotonic() - start), 1.0)
        try:
            return Client(scheduler, timeout=left, direct_to_workers=True), True
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(
                f"no dask scheduler answered at {scheduler!r} within {timeout} s "
                f"({type(exc).__name__}: {exc}). {hint}"
            ) from exc

    def _live_workers(self) -> list[str]:
        """The workers that can take sub-envs: those the scheduler knows, less the stuck
        ones (a stuck worker whose timed-out call has come back since is taken back)."""
        for address, call in list(self._stuck.items()):
            if call.done():
                del self._stuck[address]
        known = self.client.scheduler_info(n_workers=-1)["workers"]
        return sorted(w for w in known if w not in self._stuck)

    def _start(self, indices: list[int], workers: list[str], timeout, warm_up=False) -> None:
        """Create the actors of sub-envs ``indices`` on ``workers`` (loosely: another
        worker takes one whose worker is gone) and wait up to ``timeout`` s for them.

        With ``warm_up`` the first one starts alone and runs a cycle, which compiles (or
        loads from numba's on-disk cache) every kernel, so that the others only load it.
        """
        todo = list(zip(indices, workers, strict=True))
        for batch in [todo[:1], todo[1:]] if warm_up else [todo]:
            for i, worker in batch:
                self._handles[i] = self.client.submit(
                    _SubEnv,
                    self.env_kwargs,
                    self.max_episode_steps,
                    warm_up and i == indices[0],
                    actor=True,
                    key=f"swimenv-sub-env-{i}-{uuid.uuid4().hex[:8]}",
                    workers=[worker],
                    allow_other_workers=True,
                )
            for i, _ in batch:
                actor = self._handles[i].result(timeout=timeout)
                # an unpickled proxy binds to the process's default client
                # (distributed.actor.Actor._try_bind_worker_client): bind it to ours, and
                # to our future, whose state tells when its worker is lost
                actor._client, actor._future = self.client, self._handles[i]
                self._actors[i] = actor

    @property
    def addresses(self) -> list[str]:
        """The address of the worker that holds each sub-env."""
        return [actor._address for actor in self._actors]

    def _send(self, i: int, method: str, *args: Any) -> Any:
        try:
            return getattr(self._actors[i], method)(*args)
        except Exception as exc:  # the proxy refuses calls once its worker is known lost
            return exc  # for _wait to report

    def _wait(self, i: int, future: Any) -> tuple[bool, Any]:
        """The ``(ok, value)`` of an actor call; _WorkerLost if its worker is gone,
        _TimedOut when it has not come back ``step_timeout`` s after the calls were sent."""
        address = self._actors[i]._address
        if isinstance(future, Exception):
            raise _WorkerLost(f"dask worker {address} died: {type(future).__name__}: {future}")
        limit = self.step_timeout
        deadline = None if limit is None else self._sent_at + limit
        while True:
            done = future.done()  # then what it raises is its outcome, not our timeout
            wait = _POLL_S if deadline is None else min(_POLL_S, deadline - time.monotonic())
            if wait <= 0 and not done:
                self._stuck[address] = future
                raise _TimedOut(
                    f"dask worker {address} timed out: no answer within step_timeout="
                    f"{limit:g} s (a stopped or hung worker); its actor is abandoned"
                )
            # a done future still needs a round trip through the client's event loop, which
            # can take longer than a poll's leftover milliseconds on loaded cores
            fetch = _DONE_FETCH_S if done else max(wait, 1e-3)
            try:
                return future.result(timeout=fetch)
            except (Exception, asyncio.CancelledError) as exc:
                # the env's own errors come back as (False, ...): anything raised is dask's
                if done or not isinstance(exc, TimeoutError):
                    raise _WorkerLost(
                        f"dask worker {address} died: {type(exc).__name__}: {exc}"
                    ) from exc
            # still running: a slow step, or a call that will never return (distributed.actor
            # awaits a lost actor's unfinished task future, whose error escapes its callback)
            status = self._handles[i].status
            if status != "finished":
                raise _WorkerLost(f"dask worker {address} died: actor task {status}")

    def _unwrap(self, i: int, result: tuple[bool, Any]) -> Any:
        ok, value = result
        if ok:
            return value
        exc, text = value
        exc.add_note(f"raised by sub-env {i} on dask worker {self._actors[i]._address}:\n{text}")
        raise exc

    def _replace(self, indices: list[int], seeds: list[int | None], options: list) -> list:
        """Fresh actors for the sub-envs ``indices`` whose workers were lost, reset with
        ``seeds`` and ``options``; returns their ``(obs, reset_info)``."""
        dead = {self._actors[i]._address for i in indices}
        self.client.cancel([self._handles[i] for i in indices])
        start = time.monotonic()
        # a nanny restarts a killed worker in ~1 s (new address): give it respawn_wait s,
        # so that the replacement does not share a core with another sub-env; a stuck
        # (stopped) worker is not restarted, so it is not waited for
        expected = self._n_live - len(dead & self._stuck.keys())
        while True:
            live = [w for w in self._live_workers() if w not in dead]
            waited = time.monotonic() - start
            if live and (len(live) >= expected or waited > self.respawn_wait):
                break
            if waited > self.respawn_timeout:
                raise RuntimeError(
                    f"no live dask worker to replace sub-envs {indices} within "
                    f"{self.respawn_timeout} s (lost: {sorted(dead)})"
                )
            time.sleep(0.1)
        self._n_live = len(live)
        load = Counter(a._address for j, a in enumerate(self._actors) if j not in indices)
        workers = []
        for _ in indices:  # least-loaded first, then in address order
            worker = min(live, key=lambda w: (load[w], live.index(w)))
            load[worker] += 1
            workers.append(worker)
        try:
            self._start(indices, workers, self.respawn_timeout)
            self._sent_at = time.monotonic()
            futures = [self._send(i, "reset", seeds[k], options[k]) for k, i in enumerate(indices)]
            return [self._unwrap(i, self._wait(i, futures[k])) for k, i in enumerate(indices)]
        except _WorkerLost as exc:
            raise RuntimeError(f"the replacement of sub-envs {indices} failed: {exc}") from exc

    # -------------------------------------------------------------------- the VecEnv API
    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError("this DaskVecEnv is closed: make a new one")

    def _send_all(self, method: str, args: list[tuple]) -> list[Any]:
        """One call of ``method`` per sub-env (``args[i]`` its arguments), timed from now."""
        self._sent_at = time.monotonic()
        return [self._send(i, method, *a) for i, a in enumerate(args)]

    def reset(self) -> np.ndarray:
        """Reset every sub-env, with the seeds given to :meth:`seed` (sub-env i: seed + i)."""
        self._check_open()
        seeds, options = self._seeds, [o or None for o in self._options]
        if any(s is not None for s in seeds):  # replacements' seeds follow the given ones
            self._respawn_rng = np.random.default_rng([s for s in seeds if s is not None])
        self._pending = None
        futures = self._send_all("reset", [(seeds[i], options[i]) for i in range(self.num_envs)])
        results, lost = self._gather(futures)
        if lost:
            fresh = self._replace(list(lost), [seeds[i] for i in lost], [options[i] for i in lost])
            results.update(zip(lost, fresh, strict=True))
        for i, (obs, info) in results.items():
            self._last_obs[i], self.reset_infos[i] = obs, info
        self._reset_seeds()
        self._reset_options()
        return self._last_obs.copy()

    def _gather(self, futures: list[Any]) -> tuple[dict[int, Any], dict[int, str]]:
        """Values of one call per sub-env, and why each lost one was lost."""
        results, lost = {}, {}
        for i, future in enumerate(futures):
            try:
                result = self._wait(i, future)
            except _WorkerLost as exc:
                lost[i] = str(exc)
                self.worker_failures.append(f"sub-env {i}: {exc}")
                log.warning("sub-env %d: %s; replacing it", i, exc)
                continue
            results[i] = self._unwrap(i, result)
        return results, lost

    def step_async(self, actions: np.ndarray) -> None:
        """Send the batch of actions (real numbers, shape (num_envs, width): the env's gait
        family's action width) to the actors.

        ValueError for another shape or non-real values; the step raises
        :class:`gymnasium.error.ResetNeeded` before the first :meth:`reset`.
        """
        self._check_open()
        actions = as_actions(actions, (self.num_envs, *self.action_space.shape))
        self._pending = self._send_all("step", [(a,) for a in actions])

    def step_wait(self):
        """Gather the cycle of every sub-env; finished ones are reset in the same step,
        and a sub-env whose worker was lost ends its episode as a failure and continues
        in a fresh actor (so does one that times out: ``step_timeout``)."""
        self._check_open()
        if self._pending is None:
            raise RuntimeError("step_wait() without step_async()")
        futures, self._pending = self._pending, None
        results, lost = self._gather(futures)
        if lost:
            seeds = [int(self._respawn_rng.integers(2**31)) for _ in lost]
            fresh = self._replace(list(lost), seeds, [None] * len(lost))
            for (i, why), (obs, reset_info) in zip(lost.items(), fresh, strict=True):
                # the keys of the sub-env's own info: the family's shape parameters too
                info = {**dict.fromkeys(self.info_keys, float("nan")), FAILURE_KEY: why}
                info["terminal_observation"] = self._last_obs[i].copy()
                info["TimeLimit.truncated"] = False
                results[i] = (obs, self.failure_reward, True, info, reset_info)
        rows = [results[i] for i in range(self.num_envs)]  # (obs, reward, done, info, reset)
        for i, row in enumerate(rows):
            if row[2]:
                self.reset_infos[i] = row[4]
        self._last_obs[:] = obs = np.array([row[0] for row in rows], np.float32)
        rewards = np.array([row[1] for row in rows], np.float32)
        return obs, rewards, np.array([row[2] for row in rows]), [row[3] for row in rows]

    def close(self) -> None:
        """Close the sub-envs and their actors, then the client and cluster if this env
        made them (a lost worker's sub-env is skipped)."""
        if self.closed:
            return
        self.closed = True
        # a stuck worker's actor is not asked: it would not answer
        live = [i for i, a in enumerate(self._actors) if a and a._address not in self._stuck]
        futures = [self._send(i, "close") for i in live]
        deadline = time.monotonic() + _CLOSE_WAIT_S
        for future in futures:
            try:
                future.result(timeout=max(deadline - time.monotonic(), 1e-3))
            except (Exception, asyncio.CancelledError):
                pass  # a lost worker has nothing left to close (nor a future to wait on)
        handles = [h for h in self._handles if h is not None]
        if handles and self.client.status == "running":
            self.client.cancel(handles)
        if self._own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def _call(self, method: str, indices: VecEnvIndices, *args: Any) -> list[Any]:
        self._check_open()
        chosen = list(self._get_indices(indices))
        self._sent_at = time.monotonic()
        futures = [self._send(i, method, *args) for i in chosen]
        out = []
        for i, future in zip(chosen, futures, strict=True):
            try:
                out.append(self._unwrap(i, self._wait(i, future)))
            except _WorkerLost as exc:
                raise RuntimeError(f"{method} on sub-env {i}: {exc}") from exc
        return out

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of each requested sub-env (through its wrappers), by value."""
        return self._call("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of each requested sub-env (on the wrapper that has it)."""
        self._call("set_attr", indices, attr_name, value)

    def env_method(self, method_name: str, *args, indices: VecEnvIndices = None, **kwargs):
        """Call a method of each requested sub-env on its worker; returns the results."""
        return self._call("env_method", indices, method_name, args, kwargs)

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """Whether each requested sub-env is wrapped in ``wrapper_class`` (by its module
        and name, so that workers need not import the wrapper's module)."""
        key = (wrapper_class.__module__, wrapper_class.__qualname__)
        return [key in names for names in self._call("wrapper_names", indices)]


def make_dask_vec_env(
    num_envs: int,
    scheduler: str | None = None,
    seed: int | None = None,
    max_episode_steps: int | None = MAX_EPISODE_STEPS,
    **env_kwargs: Any,
) -> DaskVecEnv:
    """A :class:`DaskVecEnv` of ``num_envs`` sub-envs (on a LocalCluster, or on the
    scheduler at ``scheduler``), seeded with ``seed`` (sub-env i: seed + i) when given."""
    venv = DaskVecEnv(
        num_envs, scheduler=scheduler, max_episode_steps=max_episode_steps, **env_kwargs
    )
    if seed is not None:
        venv.seed(seed)
    return venv
