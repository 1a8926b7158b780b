"""What a :class:`portdock.learn.dqn.DQN` checkpoint holds, and how a DQN is rebuilt from one.

Everything needed to continue training exactly: the config, the seeds, the counters, both
networks, the optimizer, the replay memories, every generator, the batched environments
and the histories, as tensors, numbers and text (``torch.load(weights_only=True)`` reads
it). Files are written atomically by :func:`portdock.learn.checkpoint.save`.

Introduced in chapter 3, *DQN*.
"""

from __future__ import annotations

import json

import torch

from . import checkpoint as ckpt
from ..files import task_fingerprint
from .config import DQNConfig

__all__ = ["CHECKPOINT_KEYS", "state_dict", "from_state_dict", "save", "load"]

#: The entries of a :meth:`DQN.save` checkpoint (:meth:`DQN.load` names a missing one).
CHECKPOINT_KEYS = ("config", "seeds", "counters", "seconds", "online", "target", "optimizer", "replay", "rngs",
                   "envs", "states", "loss", "loss_count", "histories")


def state_dict(agent) -> dict:
    """Everything :func:`from_state_dict` needs to continue training ``agent`` exactly."""
    return {
        "kind": "portdock.learn.dqn",
        "config": agent.config.to_json(),
        "seeds": torch.tensor(agent.seeds),
        "task": task_fingerprint(agent.env.model),
        "counters": torch.tensor([agent.step, agent.updates]),
        "seconds": agent.seconds,
        "online": agent.online.state_dict(),
        "target": agent.target.state_dict(),
        "optimizer": agent.optimizer.state_dict(),
        "replay": agent.replay.state_dict(),
        "rngs": json.dumps([r.bit_generator.state for r in agent.rngs]),
        "envs": agent.envs.state_dict(),
        "states": torch.as_tensor(agent.states),
        "loss": torch.as_tensor(agent._loss_sum), "loss_count": agent._loss_count,
        "histories": json.dumps(agent.histories),
    }


def from_state_dict(cls, state: dict, env):
    """A ``cls`` (a :class:`DQN`) rebuilt from :func:`state_dict` (checked by the caller to be for ``env``)."""
    config = DQNConfig.from_json(state["config"])
    agent = cls(env, config, state["seeds"].tolist())
    agent.step, agent.updates = (int(v) for v in state["counters"])
    agent.seconds = float(state["seconds"])
    agent.online.load_state_dict(state["online"])
    agent.target.load_state_dict(state["target"])
    agent.optimizer.load_state_dict(state["optimizer"])
    agent.replay.load_state_dict(state["replay"])
    for rng, s in zip(agent.rngs, json.loads(state["rngs"])):
        rng.bit_generator.state = s
    agent.envs.load_state_dict(state["envs"])
    agent.states = state["states"].numpy().copy()
    agent._loss_sum = state["loss"].numpy().copy()
    agent._loss_count = int(state["loss_count"])
    agent.histories = json.loads(state["histories"])
    return agent


def save(agent, path):
    """Write ``agent``'s checkpoint to ``path`` atomically: the previous file survives any failure."""
    return ckpt.save(state_dict(agent), path)


def load(cls, path, env):
    """A ``cls`` (a :class:`DQN`) rebuilt from :func:`save`'s file, for the same task ``env``."""
    saved = ckpt.load(path, kind="portdock.learn.dqn", task=task_fingerprint(env.unwrapped.model),
                      keys=CHECKPOINT_KEYS)
    return from_state_dict(cls, saved, env)
