"""The replay memories of ``M`` learners under their earlier names (one family: :mod:`portdock.replay`).

:mod:`portdock.learn.replay` holds the one implementation, with a leading member axis;
these names build its ``M``-member form with the arguments in the order they always had
(``rngs`` first). Introduced in chapter 5, *Prioritized replay*.
"""

from __future__ import annotations

import numpy as np

from .replay import PrioritizedReplayBuffer, ReplayBuffer
from .sumtree import SumTree

__all__ = ["StackedSumTree", "StackedReplayBuffer", "StackedPrioritizedReplayBuffer"]


class StackedSumTree(SumTree):
    """``members`` sum trees of ``capacity`` leaves: :class:`SumTree` with ``members`` given."""

    def __init__(self, members: int, capacity: int):
        super().__init__(capacity, members)


class StackedReplayBuffer(ReplayBuffer):
    """``M`` uniform memories, one per generator in ``rngs``: :class:`ReplayBuffer` with ``rngs``."""

    def __init__(self, rngs, capacity: int, obs_dtype=np.int64):
        super().__init__(capacity, obs_dtype=obs_dtype, rngs=rngs)


class StackedPrioritizedReplayBuffer(PrioritizedReplayBuffer):
    """``M`` prioritized memories (eqs. 5-6): :class:`PrioritizedReplayBuffer` with ``rngs``."""

    def __init__(self, rngs, capacity: int, obs_dtype=np.int64, alpha: float = 0.5, eps: float = 1e-3):
        super().__init__(capacity, obs_dtype=obs_dtype, alpha=alpha, eps=eps, rngs=rngs)
