"""Dask clusters for :class:`swimenv.dask_vec.DaskVecEnv`: the LocalCluster it starts, the
bounded check that an address is a dask scheduler, and the check of its time limits.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import math
from typing import Any

import numpy as np

__all__ = ["WORKER_ENV", "local_cluster", "probe_scheduler", "seconds"]

#: Environment of the LocalCluster's worker processes (set before numba is imported).
WORKER_ENV = {"NUMBA_NUM_THREADS": "1"}


def seconds(value: Any, name: str, allow_none: bool = False) -> float | None:
    """``value`` as a positive finite number of seconds, else ValueError naming ``name``."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a positive number of seconds"
                         f"{' or None' if allow_none else ''}, got {value!r}")  # fmt: skip
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be a positive finite number of seconds"
                         f"{' or None' if allow_none else ''}, got {value!r}")  # fmt: skip
    return float(value)


def probe_scheduler(address: str, timeout: float) -> dict[str, Any]:
    """The identity of the dask scheduler at ``address``, asked within ``timeout`` s in
    all (the TCP connect, distributed's handshake and one ``identity`` call together:
    ``distributed.Client`` bounds only the first, so a server that accepts and then stays
    silent would hold it for ever). Raises ConnectionError naming the address when nothing
    answers in time, the answer is not a dask message, or it is not a scheduler's."""
    from distributed.comm import connect

    async def ask() -> Any:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity"})
            return await comm.read()
        finally:
            comm.abort()

    async def bounded() -> Any:
        return await asyncio.wait_for(ask(), timeout)

    # a thread of its own: the caller may already run an event loop (a notebook)
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        try:
            reply = pool.submit(asyncio.run, bounded()).result()
        except (TimeoutError, asyncio.TimeoutError):
            raise ConnectionError(f"no dask scheduler answered at {address!r} within "
                                  f"{timeout} s") from None  # fmt: skip
        except Exception as exc:  # a web server, garbage: distributed's reader fails anyhow
            raise ConnectionError(
                f"{address!r} answered, but not as a dask scheduler "
                f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]})"
            ) from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ConnectionError(f"{address!r} answered, but not as a dask scheduler "
                              f"(identity {str(reply)[:200]!r})")  # fmt: skip
    return reply


def local_cluster(n_workers: int):
    """A LocalCluster of ``n_workers`` single-threaded worker processes that run numba
    with one thread (:data:`WORKER_ENV`); its nanny restarts a worker that dies."""
    from dask.distributed import LocalCluster

    return LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # a free port: several clusters may run (client.dashboard_link)
        env=dict(WORKER_ENV),
    )
