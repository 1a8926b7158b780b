"""Many docking episodes advanced in one numpy call: :class:`BatchedPortEnv`.

The batched env reads the exact tables of :class:`portdock.world.model.PortModel`, so a step
of ``n`` vessels is a handful of array lookups. It reproduces the single
:class:`portdock.PortDockingEnv` exactly: env ``i`` seeded with ``seeds[i]`` draws the same
uniform numbers in the same order (one per reset, one per step) as a single env reset
with that seed, wrapped in a ``TimeLimit`` of ``max_episode_steps`` and reset without a
seed after each episode. A test checks it step by step.

Episodes that end are reset in the same call ("same-step" autoreset): the returned
states are the new starts and ``info["final_state"]`` holds the states the ending steps
reached, which is what a replay buffer stores.

Introduced in chapter 1, *The port as a grid world*; the learners use it from chapter 2.
"""

from __future__ import annotations

import json

import numpy as np
from gymnasium.utils import seeding

from .env import PortDockingEnv, encode, time_limit
from .model import PortModel

__all__ = ["BatchedPortEnv"]


class BatchedPortEnv:
    """``n_envs`` independent docking episodes stepped together.

    Args:
        env: a :class:`portdock.PortDockingEnv` (its model, observation encoding and
            starts are used) or a :class:`portdock.world.model.PortModel`.
        n_envs: number of parallel episodes.
        max_episode_steps: the time limit (truncation), as ``TimeLimit`` would apply;
            default the limit of the ``TimeLimit`` wrapping ``env`` (as from
            ``gymnasium.make``), else 400.
        block: uniform numbers drawn per env at a time (a speed knob, no effect on results).
        start_states: states to start episodes from, uniformly; default the map's starts.
            Passing every water state reachable from the berth gives *exploring starts*,
            which change what the learner sees but not the optimal policy.
    """

    def __init__(self, env, n_envs: int, max_episode_steps: int | None = None,
                 block: int = 1024, start_states=None):
        if isinstance(env, PortModel):
            self.model, self.observation = env, "index"
        elif isinstance(getattr(env, "unwrapped", None), PortDockingEnv):
            self.model, self.observation = env.unwrapped.model, env.unwrapped.observation
        else:
            raise TypeError(f"expected a PortDockingEnv or PortModel, got {type(env).__name__}")
        if n_envs < 1:
            raise ValueError(f"n_envs must be at least 1, got {n_envs}")
        if max_episode_steps is None:
            max_episode_steps = time_limit(env)
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be at least 1, got {max_episode_steps}")
        self.n_envs, self.max_episode_steps, self._block = int(n_envs), int(max_episode_steps), block
        m = self.model
        self._next = m.next_state.reshape(-1, m.next_state.shape[-1])  # (S*A, K)
        self._reward = m.reward.reshape(self._next.shape)
        self._terminal = m.terminal.reshape(self._next.shape)
        self._cdf0 = m.cdf[..., 0].reshape(-1)  # thresholds for drifting >= 1 and >= 2 cells
        self._cdf1 = m.cdf[..., 1].reshape(-1)
        self._starts = m.start_states() if start_states is None else np.asarray(start_states, dtype=np.int64)
        if self._starts.ndim != 1 or self._starts.size == 0:
            raise ValueError("start_states must be a non-empty list of state indices")
        ok = np.zeros(m.n_states, dtype=bool)
        ok[m.water_states()] = True
        if self._starts.min() < 0 or self._starts.max() >= m.n_states or not ok[self._starts].all():
            raise ValueError("every start state must be a water cell connected to the berth, not the berth")
        self._rows = np.arange(self.n_envs)
        self.states = np.zeros(self.n_envs, dtype=np.int64)
        self.elapsed = np.zeros(self.n_envs, dtype=np.int64)
        self.episode_return = np.zeros(self.n_envs)
        self._rngs: list[np.random.Generator] = []

    # -- randomness: one stream per env, drawn in blocks ----------------------------
    def _refill(self, i: int) -> None:
        self._buf[i] = self._rngs[i].random(self._block)
        self._ptr[i] = 0

    def _uniform(self, rows: np.ndarray) -> np.ndarray:
        """The next uniform number of each env in ``rows`` (in order, as a single env)."""
        u = self._buf[rows, self._ptr[rows]]
        self._ptr[rows] += 1
        full = rows[self._ptr[rows] == self._block]
        for i in full:
            self._refill(i)
        return u

    def _pick_starts(self, rows: np.ndarray) -> np.ndarray:
        u = self._uniform(rows)
        n = len(self._starts)
        return self._starts[np.minimum((u * n).astype(np.int64), n - 1)]

    # -- the API --------------------------------------------------------------------
    def reset(self, seed=None):
        """Reset every env: ``seed`` an int (env ``i`` gets ``seed + i``), a list, or ``None``."""
        if seed is None:
            seeds = [None] * self.n_envs
        elif np.isscalar(seed):
            seeds = [int(seed) + i for i in range(self.n_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.n_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.n_envs} envs")
        self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self._buf = np.empty((self.n_envs, self._block))
        self._ptr = np.zeros(self.n_envs, dtype=np.int64)
        for i in range(self.n_envs):
            self._refill(i)
        self.states = self._pick_starts(self._rows)
        self.elapsed[:] = 0
        self.episode_return[:] = 0.0
        return self.observe(self.states)

    def observe(self, states: np.ndarray) -> np.ndarray:
        """Encode states with the env's observation encoding."""
        return encode(self.model, self.observation, states)

    def step(self, actions):
        """Advance every env one step.

        Returns ``(obs, rewards, terminated, truncated, info)`` as arrays over envs.
        ``info`` has ``final_state`` (the state each step reached, before any reset),
        ``final_obs`` its encoding, and ``episode_return`` / ``episode_length`` (filled
        where an episode ended, else 0).
        """
        if not self._rngs:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        if (actions.shape != (self.n_envs,) or not np.issubdtype(actions.dtype, np.integer)
                or actions.min() < 0 or actions.max() > 3):
            raise ValueError(f"actions must be {self.n_envs} integers in 0..3, got {actions!r}")
        sa = self.states * 4 + actions
        u = self._uniform(self._rows)
        k = (u >= self._cdf0[sa]).astype(np.int64) + (u >= self._cdf1[sa])
        final = self._next[sa, k]
        rewards = self._reward[sa, k]
        terminated = self._terminal[sa, k]
        self.elapsed += 1
        # as TimeLimit: the last allowed step is truncated even when it also terminates
        truncated = self.elapsed >= self.max_episode_steps
        self.episode_return += rewards
        done = terminated | truncated
        info = {
            "final_state": final,
            "final_obs": self.observe(final),
            "episode_return": np.where(done, self.episode_return, 0.0),
            "episode_length": np.where(done, self.elapsed, 0),
        }
        states = final.copy()
        if done.any():
            rows = np.flatnonzero(done)
            states[rows] = self._pick_starts(rows)
            self.elapsed[rows] = 0
            self.episode_return[rows] = 0.0
        self.states = states
        return self.observe(states), rewards, terminated, truncated, info

    # -- checkpoints ----------------------------------------------------------------
    def state_dict(self) -> dict:
        """Everything needed to continue exactly where this batch of episodes is (tensors)."""
        import torch  # only checkpoints need torch; the env itself does not

        return {
            "rngs": json.dumps([g.bit_generator.state for g in self._rngs]),
            "buf": torch.as_tensor(self._buf), "ptr": torch.as_tensor(self._ptr),
            "states": torch.as_tensor(self.states), "elapsed": torch.as_tensor(self.elapsed),
            "episode_return": torch.as_tensor(self.episode_return),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; the env must have the same number of episodes."""
        if state["states"].shape[0] != self.n_envs:
            raise ValueError(f"state for {state['states'].shape[0]} envs, this batch has {self.n_envs}")
        self._rngs = [seeding.np_random(0)[0] for _ in range(self.n_envs)]
        for g, s in zip(self._rngs, json.loads(state["rngs"])):
            g.bit_generator.state = s
        self._buf = state["buf"].numpy().copy()
        self._block = int(self._buf.shape[-1])  # the stream continues as saved, whatever block was given
        self._ptr = state["ptr"].numpy().copy()
        self.states = state["states"].numpy().copy()
        self.elapsed = state["elapsed"].numpy().copy()
        self.episode_return = state["episode_return"].numpy().copy()
