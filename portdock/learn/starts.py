"""Where training episodes start: the map's own starts, or *exploring starts* across the port.

Both learners draw exploring starts the same way (:func:`training_starts`): uniformly from
:func:`exploring_start_states`, the water cells connected to the berth (the berth itself
excluded), optionally mixed with the map's own starts. The optimal policy does not depend on
where episodes start, so this changes how fast the port is explored, not what is learned;
policies are always scored from the map's real starts.

Introduced in chapter 2, *Tabular Q-learning*.
"""

from __future__ import annotations

import numpy as np

__all__ = ["exploring_start_states", "training_starts"]


def exploring_start_states(model) -> np.ndarray:
    """States an exploring start may draw: water connected to the berth, minus the berth."""
    return model.water_states()


def training_starts(model, exploring: bool, start_share: float = 0.0):
    """The start states of training episodes: None (the map's own), or a list to draw uniformly from.

    With ``exploring``, every water cell connected to the berth; ``start_share`` in
    ``[0, 1)`` is the share of episodes that start at the map's own starts instead (they
    are repeated in the list so that a uniform draw picks one of them that often).
    """
    if not exploring:
        return None
    starts = exploring_start_states(model)
    if start_share > 0:
        own = model.start_states()
        copies = int(round(start_share / (1 - start_share) * len(starts) / len(own)))
        starts = np.concatenate([starts, np.repeat(own, max(1, copies))])
    return starts
