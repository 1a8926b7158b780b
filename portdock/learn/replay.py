"""Replay memory: the uniform :class:`ReplayBuffer`, and (from :mod:`portdock.learn.prioritized`) :class:`PrioritizedReplayBuffer`.

Introduced in chapter 5, *Prioritized replay*. The prioritized buffer follows Section III.A
and Algorithm 1 of the paper (proportional prioritization of Schaul et al., 2016):

- eq. (6): a transition's priority is ``p_i = |delta_i| + eps``;
- eq. (5): it is drawn with probability ``P(i) = p_i^alpha / sum_k p_k^alpha``;
- Algorithm 1, line 9: importance weights ``w_i = (N * P(i))^(-beta)``, normalised by their
  maximum over the sampled batch (as in Schaul et al.), so that the largest is 1.

**One implementation, a member axis.** :class:`portdock.learn.dqn.DQN` trains ``M`` learners
side by side, each with its own memory. Every array here has a leading member axis
(row ``m`` is member ``m``'s memory) and every operation is one pass of numpy calls for
all members; each member draws from its own ``numpy.random.Generator``. A buffer made
with one ``rng`` is the single memory chapter 5 teaches (``M = 1``): it takes and returns
arrays without the member axis. Made with ``rngs=[g_0, ..., g_{M-1}]`` it is ``M``
memories whose arrays are ``(M, ...)``. Member ``m`` of a stacked buffer draws exactly
what a single buffer holding its transitions draws with its generator, to the bit.

Both buffers return a :class:`ReplaySample` that carries ``indices`` and ``weights``; the
uniform buffer returns weights of 1 and ignores ``update_priorities``, so a learner never
branches on the buffer class.
"""

from __future__ import annotations

import json
from typing import NamedTuple

import numpy as np

from ..validate import check_rng, positive_int

__all__ = ["ReplaySample", "ReplayBuffer"]


class ReplaySample(NamedTuple):
    """A minibatch of transitions, the same type from either buffer.

    ``indices`` are the buffer slots drawn (pass them back to ``update_priorities``);
    ``weights`` (float32) are the importance-sampling weights ``w_j`` of Algorithm 1, all
    1 when sampling is uniform. Rewards are float32, actions int64, ``terminated`` bool.
    Arrays are ``(B, ...)`` from a single buffer, ``(M, B, ...)`` from ``M`` members.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    indices: np.ndarray
    weights: np.ndarray


class ReplayBuffer:
    """Ring buffer of the last ``capacity`` transitions, sampled uniformly with replacement.

    Args:
        capacity: the replay memory size ``N`` per member (Table II: 10 000).
        obs_shape: shape of one observation (``()`` for a state index).
        obs_dtype: dtype of observations.
        rng: the ``numpy.random.Generator`` of a single memory (default: a fresh one).
        rngs: instead of ``rng``, one generator per member: ``M = len(rngs)`` memories
            whose arrays carry a leading member axis. Every member adds the same number of
            transitions per step, so the ring position and size are shared; the contents
            and the generators are not.
    """

    def __init__(self, capacity: int, obs_shape=(), obs_dtype=np.int64, rng=None, *, rngs=None):
        self.single = rngs is None
        if self.single:
            self.rngs = [check_rng(rng)]
        else:
            self.rngs = list(rngs)
            if not self.rngs or not all(isinstance(g, np.random.Generator) for g in self.rngs):
                raise TypeError("rngs must be a non-empty list of numpy.random.Generator, one per member")
        self.members = M = len(self.rngs)
        self.capacity = N = positive_int("capacity", capacity)
        self.obs_shape = (obs_shape,) if isinstance(obs_shape, int) else tuple(obs_shape)
        self.obs_dtype = obs_dtype
        self._obs = np.zeros((M, N, *self.obs_shape), dtype=obs_dtype)
        self._next_obs = np.zeros_like(self._obs)
        self._actions = np.zeros((M, N), dtype=np.int64)
        self._rewards = np.zeros((M, N), dtype=np.float32)
        self._terminated = np.zeros((M, N), dtype=bool)
        self._ended = np.zeros((M, N), dtype=bool)  # the episode ended here (terminated or cut by the time limit)
        self._member_rows = np.arange(M)[:, None]
        self._offsets = self._member_rows * N  # slot i of member m is row m N + i of the flat views
        self._flat = {k: getattr(self, "_" + k).reshape(M * N, *getattr(self, "_" + k).shape[2:])
                      for k in ("obs", "actions", "rewards", "next_obs", "terminated", "ended")}  # views, no copies
        self._pos = 0  # the slot the next transition goes to
        self._size = 0

    @property
    def rng(self) -> np.random.Generator:
        """A single memory's generator."""
        return self.rngs[0]

    def __len__(self) -> int:
        """The number of transitions each member has stored (at most ``capacity``)."""
        return self._size

    def add(self, obs, actions, rewards, next_obs, terminated, ended=None) -> np.ndarray:
        """Store a batch of ``n`` transitions per member; return their slots ``(n,)``.

        Arrays are ``(n, ...)`` for a single memory, ``(M, n, ...)`` for ``M``. ``ended``
        marks the transitions after which their episode ended, by termination or by the
        time limit (default: ``terminated``); :meth:`n_step` stops a return there. The oldest
        transitions are overwritten once the buffer is full; if ``n`` exceeds ``capacity``
        only the newest ``capacity`` of the batch are kept.
        """
        ended = terminated if ended is None else ended
        actions = np.asarray(actions)
        lead = (actions.shape[:1] if actions.ndim == 1 else (-1,)) if self.single else \
            (actions.shape if actions.ndim == 2 and actions.shape[0] == self.members else (-1, -1))
        n = lead[-1]
        if n < 1:
            raise ValueError(f"actions must be a non-empty 1-D batch, got shape {actions.shape}" if self.single
                             else f"actions must be a ({self.members}, n) batch, got shape {actions.shape}")
        batch = {}
        for name, arr, tail in (("obs", obs, self.obs_shape), ("actions", actions, ()),
                                ("rewards", rewards, ()), ("next_obs", next_obs, self.obs_shape),
                                ("terminated", terminated, ()), ("ended", ended, ())):
            arr = np.asarray(arr)
            if arr.shape != (*lead, *tail):
                raise ValueError(f"{name} has shape {arr.shape}, expected {(*lead, *tail)}" +
                                 (f" (a batch of {n} transitions, as in actions)" if self.single else " as the actions"))
            batch[name] = arr[None] if self.single else arr
        skip = max(0, n - self.capacity)  # overwritten within this very batch
        slots = (self._pos + skip + np.arange(n - skip)) % self.capacity
        for name, arr in batch.items():
            getattr(self, "_" + name)[:, slots] = arr[:, skip:]
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self._size + n, self.capacity)
        return slots

    def _check_can_sample(self, batch_size) -> int:
        batch_size = positive_int("batch_size", batch_size)
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer: add transitions first")
        return batch_size

    def _gather(self, indices: np.ndarray, weights: np.ndarray) -> ReplaySample:
        """The ``(M, B)`` transitions at ``indices``, without the member axis for a single memory."""
        f = self._flat
        if self.single:  # one memory: plain 1-D gathers
            i = indices[0]
            return ReplaySample(f["obs"][i], f["actions"][i], f["rewards"][i], f["next_obs"][i], f["terminated"][i],
                                i, weights[0])
        i = indices + self._offsets
        return ReplaySample(f["obs"][i], f["actions"][i], f["rewards"][i], f["next_obs"][i], f["terminated"][i],
                            indices, weights)

    def sample(self, batch_size: int, beta: float | None = None) -> ReplaySample:
        """Draw ``batch_size`` transitions per member uniformly with replacement (``beta`` is ignored).

        The weights are all 1, so the same learner code serves both buffers.
        """
        batch_size = self._check_can_sample(batch_size)
        indices = np.stack([g.integers(0, self._size, size=batch_size) for g in self.rngs])
        return self._gather(indices, np.ones(indices.shape, dtype=np.float32))

    def update_priorities(self, indices, td_errors) -> None:
        """Do nothing: uniform replay has no priorities (kept so learners need no branch)."""

    def n_step(self, indices, n: int, gamma: float, stride: int = 1):
        """The ``n``-step returns of the transitions at ``indices``: ``(returns, next_obs, terminated, discounts)``.

        ``R = r_t + γ r_{t+1} + ... + γ^(k-1) r_{t+k-1}`` over the ``k <= n`` transitions of
        the same episode stored after slot ``t`` (every ``stride`` slots: a learner that
        steps ``stride`` episodes at once stores one transition of each per step), with the
        state ``s_{t+k}`` it reaches and ``γ^k``, the discount of its bootstrap, so that the
        target is ``y = R + γ^k (1 - terminated) v(s_{t+k})``. The sum is cut where the
        episode terminated (no bootstrap), stops where it was cut by the time limit (a
        bootstrap from the state it reached) and at the newest transition stored (a shorter
        return, still bootstrapped). ``n = 1`` gives the stored transitions and ``γ``.
        Arrays are shaped like ``indices``: ``(B,)`` or ``(M, B)``.
        """
        n, stride = positive_int("n", n), positive_int("stride", stride)
        idx = np.asarray(indices, dtype=np.int64)
        flat = idx if self.single else idx + self._offsets
        f, N = self._flat, self.capacity
        age = (self._pos - 1 - idx) % N  # 0: the newest transition stored
        returns = f["rewards"][flat].astype(np.float32)
        nxt, term = f["next_obs"][flat], f["terminated"][flat]
        discounts = np.full(idx.shape, gamma, dtype=np.float32)
        alive = ~f["ended"][flat]
        for k in range(1, n):
            ok = alive & (k * stride <= age)
            if not ok.any():
                break
            later = (idx + k * stride) % N
            at = later if self.single else later + self._offsets
            returns = np.where(ok, returns + discounts * f["rewards"][at], returns)
            nxt = np.where(ok, f["next_obs"][at], nxt)
            term = np.where(ok, f["terminated"][at], term)
            discounts = np.where(ok, discounts * np.float32(gamma), discounts)
            alive = ok & ~f["ended"][at]
        return returns, nxt, term, discounts

    # -- one member as a single buffer, and checkpoints --------------------------------
    _ARRAYS = ("obs", "next_obs", "actions", "rewards", "terminated", "ended")

    def _single(self) -> "ReplayBuffer":
        return ReplayBuffer(self.capacity, self.obs_shape, self.obs_dtype)

    def member(self, m: int) -> "ReplayBuffer":
        """A copy of member ``m``'s memory as a single buffer.

        Its generator starts from a copy of member ``m``'s, so sampling from it leaves
        training untouched (and neither sees the other's later changes).
        """
        single = self._single()
        single.load_state_dict(self._member_state(m))
        return single

    def _member_state(self, m: int) -> dict:
        state = {k: getattr(self, "_" + k)[m] for k in self._ARRAYS}
        return dict(state, pos=self._pos, size=self._size, rng=json.dumps(self.rngs[m].bit_generator.state))

    def state_dict(self) -> dict:
        """Everything needed to continue exactly: contents, ring position, generator states.

        Tensors, numbers and a JSON string, as ``torch.load(weights_only=True)`` accepts; a
        single memory's arrays are stored without the member axis.
        """
        import torch  # only checkpoints need torch; the buffers themselves do not

        state = {k: torch.as_tensor((getattr(self, "_" + k)[0] if self.single else getattr(self, "_" + k)).copy())
                 for k in self._ARRAYS}
        state.update(pos=self._pos, size=self._size)
        if self.single:
            state["rng"] = json.dumps(self.rng.bit_generator.state)
        else:
            state["rngs"] = json.dumps([g.bit_generator.state for g in self.rngs])
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; the number of members, capacity and observation shape must match."""
        obs = np.asarray(state["obs"])
        mine = self._obs.shape[1:] if self.single else self._obs.shape
        if obs.shape != mine:
            raise ValueError(f"state holds observations of shape {obs.shape}, this buffer {mine} (capacity, *obs_shape)"
                             if self.single else f"state holds memories of shape {obs.shape}, this buffer {mine} "
                             "(M, capacity)")
        for name in self._ARRAYS:
            # a checkpoint from before episode ends were stored: they ended where they terminated
            getattr(self, "_" + name)[...] = np.asarray(state[name if name in state else "terminated"])
        self._pos, self._size = int(state["pos"]), int(state["size"])
        rngs = [json.loads(state["rng"])] if self.single else json.loads(state["rngs"])
        for g, s in zip(self.rngs, rngs):
            g.bit_generator.state = s

