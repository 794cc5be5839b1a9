"""The env's action and observation spaces (shared by the single and the vector env)."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["ActionBox", "action_space", "observation_space"]


class ActionBox(spaces.Box):
    """A bounded Box whose ``sample()`` draws the uniform distribution in one call.

    Gymnasium's generic ``Box.sample`` handles unbounded and half-bounded dimensions with
    masks and costs ~20 us, twice a whole env step; on a fully bounded box the same
    uniform distribution is one ``np_random.uniform`` call. Masked sampling falls back to
    the parent.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._span = self.high - self.low

    def sample(self, mask=None, probability=None):  # noqa: D102 - same contract as Box
        if mask is not None or probability is not None or self.dtype != np.float32:
            return super().sample(mask=mask, probability=probability)
        # U[0, 1) in float32 scaled onto [low, high): one generator call, no masks
        return self.low + self._span * self.np_random.random(self.shape, dtype=np.float32)


def action_space(width: int) -> ActionBox:
    """Box(-1, 1, (width,), float32): normalised f, A* and the gait family's shape
    (``width`` = :attr:`solver.gait.GaitFamily.width`)."""
    return ActionBox(-1.0, 1.0, shape=(width,), dtype=np.float32)


def observation_space(task: Any) -> spaces.Box:
    """Finite Box of the observation (see :data:`swimenv.envs.task.OBS_NAMES`): the task's
    bounds (:class:`swimenv.envs.task.SwimmerTask`), to which observations are clipped."""
    return spaces.Box(task.obs_low, task.obs_high, dtype=np.float32)
