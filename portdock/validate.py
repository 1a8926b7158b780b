"""Small argument checks that several modules share (one clear line for each bad input).

Each returns the checked value in the form its callers compute with, or raises
``ValueError`` / ``TypeError`` naming the argument and what it should be.
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["positive_int", "check_rng", "as_model", "check_fields"]


def positive_int(name: str, value) -> int:
    """``value`` as an ``int`` if it is a whole number >= 1 (not a bool), else a ValueError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def check_rng(rng) -> np.random.Generator:
    """``rng`` if it is a ``numpy.random.Generator``; None gives a fresh one; else a TypeError."""
    if rng is None:
        return np.random.default_rng()
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def _is_model(obj) -> bool:
    """Whether ``obj`` is a :class:`portdock.world.model.PortModel`, without importing the world.

    This module sits under every layer, so it imports nothing from the package; no model
    can exist before :mod:`portdock.world.model` is loaded, and once it is, its class is
    taken from there.
    """
    module = sys.modules.get("portdock.world.model")
    return module is not None and isinstance(obj, module.PortModel)


def as_model(env):
    """The :class:`portdock.PortModel` behind an env (wrapped or not), or the model itself."""
    if _is_model(env):
        return env
    model = getattr(getattr(env, "unwrapped", env), "model", None)
    if not _is_model(model):
        raise TypeError(f"expected a PortDockingEnv or PortModel, got {type(env).__name__}")
    return model


def check_fields(config, integers: dict, numbers, optional=(), booleans=()) -> None:
    """Check a config dataclass's field types, one ``ValueError`` line naming the first bad field.

    ``integers`` maps integer fields to the least value each may take; ``numbers`` names the
    fields that must be finite numbers; ``booleans`` those that must be True or False; a
    field in ``optional`` may also be None.
    """
    for name in booleans:
        if not isinstance(getattr(config, name), bool):
            raise ValueError(f"{name} must be True or False, got {getattr(config, name)!r}")
    for name, least in integers.items():
        value = getattr(config, name)
        if value is None and name in optional:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
            raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    for name in numbers:
        value = getattr(config, name)
        if value is None and name in optional:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not np.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
