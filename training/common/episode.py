"""The one episode runner: an agent swims one episode of an env, cycle by cycle.

``demo``, ``evaluate`` and ``transfer`` all run episodes through :func:`run_episode`; it
records per-cycle info values, the rewards and the failure (``info["failure"]`` of a
terminated episode), and may call back after each cycle (e.g. for a progress bar);
:class:`EpisodeBars` runs a series of episodes under progress bars.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TRACE_KEYS", "Episode", "EpisodeBars", "run_episode"]

#: The info keys of a cycle recorded by default: speed, target, power, gait and the
#: scaling-law prediction for the gait.
TRACE_KEYS = ("speed", "target_speed", "power", "frequency", "amplitude", "predicted_speed",
              "predicted_power")  # fmt: skip


@dataclass
class Episode:
    """One episode: per-cycle ``traces`` (arrays keyed like the env's info), ``rewards``,
    whether it ``terminated`` or was ``truncated``, and the ``failure`` message if any."""

    traces: dict[str, np.ndarray]
    rewards: np.ndarray
    terminated: bool = False
    truncated: bool = False
    failure: str | None = None
    last_info: dict[str, Any] = field(default_factory=dict, repr=False)

    @property
    def cycles(self) -> int:
        """Number of cycles swum."""
        return int(self.rewards.size)

    @property
    def total_reward(self) -> float:
        """Sum of the rewards."""
        return float(np.sum(self.rewards))


def run_episode(
    env: Any,
    agent: Any,
    seed: int | None = 0,
    cycles: int | None = None,
    keys: Sequence[str] | None = TRACE_KEYS,
    on_cycle: Callable[[dict[str, Any]], None] | None = None,
    targets: Mapping[int, float] | None = None,
) -> Episode:
    """Run ``agent`` (anything with SB3's ``predict(obs, deterministic=)``) in ``env``
    from ``env.reset(seed=seed)`` until the episode ends or ``cycles`` cycles are swum.

    The actions are deterministic. ``keys`` are the info keys recorded per cycle (None:
    every float-valued key of the first cycle's info); ``on_cycle(info)`` runs after
    each cycle; ``targets`` maps a cycle index to the target speed [m/s] set before it
    (``PitchingSwimmerEnv.set_target_speed``: a schedule of your own). Returns the
    :class:`Episode`. An agent with an ``on_reset(env)`` method is told of the reset
    (:class:`agents.RandomAgent` then follows the env's seed).
    """
    obs, _ = env.reset(seed=seed)
    if callable(getattr(agent, "on_reset", None)):
        agent.on_reset(env)  # e.g. RandomAgent restarts its stream from the env's seed
    rows: list[dict[str, Any]] = []
    rewards: list[float] = []
    terminated = truncated = False
    info: dict[str, Any] = {}
    while cycles is None or len(rows) < cycles:
        if targets and len(rows) in targets:
            obs = env.unwrapped.set_target_speed(targets[len(rows)])
        action, _ = agent.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        rows.append(info)
        rewards.append(float(reward))
        if on_cycle is not None:
            on_cycle(info)
        if terminated or truncated:
            break
    if keys is None:
        keys = [k for k, v in rows[0].items() if isinstance(v, float)] if rows else []
    traces = {k: np.array([float(r[k]) for r in rows]) for k in keys}
    failure = info.get("failure") if (terminated or truncated) else None
    return Episode(
        traces, np.array(rewards), bool(terminated), bool(truncated), failure, dict(info)
    )


class EpisodeBars:
    """Progress of a series of episodes: a bar over the episodes and, inside it, one over
    the cycles of the episode being swum (with its speed), so that minutes of BEM work
    show where they are. ``enabled`` False: no output at all."""

    def __init__(self, episodes: int, desc: str, enabled: bool = True) -> None:
        from tqdm.auto import tqdm  # a display dependency, loaded only to show bars

        self._tqdm, self.enabled = tqdm, bool(enabled)
        self.outer = tqdm(total=episodes, desc=desc, unit="episode", disable=not enabled)

    def run(self, env: Any, agent: Any, seed: int | None, cycles: int, label: str,
            **kwargs: Any) -> Episode:  # fmt: skip
        """:func:`run_episode` under a cycle bar labelled ``label`` (``kwargs`` go to it)."""
        with self._tqdm(total=cycles, desc=label, unit="cycle", leave=False,
                        disable=not self.enabled) as bar:  # fmt: skip

            def tick(info: dict[str, Any]) -> None:
                bar.update(1)
                if "speed" in info:
                    bar.set_postfix(U=f"{float(info['speed']):.4g}", refresh=False)

            ep = run_episode(env, agent, seed, cycles, on_cycle=tick, **kwargs)
        self.outer.update(1)
        return ep

    def close(self) -> None:
        """Close the episode bar."""
        self.outer.close()
