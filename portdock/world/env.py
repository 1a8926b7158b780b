"""The docking task as a Gymnasium environment: :class:`PortDockingEnv`.

Introduced in chapter 1, *The port as a grid world*.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .portmap import PortMap

from .ports import bundled
from .expansion import choose_depth, complexity
from .model import ACTION_NAMES, PortModel, Rewards
from .wind import WindField, check_level

__all__ = ["PortDockingEnv", "ENV_ID", "DEFAULT_MAX_EPISODE_STEPS", "OBSERVATIONS", "EVENTS", "encode", "time_limit"]

#: The id under which the env is registered with Gymnasium.
ENV_ID = "portdock/PortDocking-v0"
#: Episode length limit applied by ``gymnasium.make`` (a ``TimeLimit`` wrapper).
DEFAULT_MAX_EPISODE_STEPS = 400
#: Observation encodings: ``index`` for tables, the others for neural networks.
OBSERVATIONS = ("index", "coords", "local", "onehot")
#: Names of the step outcomes reported in ``info["event"]``.
EVENTS = ("moved", "docked", "collided")
#: Half-width of the ``local`` patch (a 5 x 5 window).
PATCH_RADIUS = 2


def encode(model: PortModel, kind: str, states: np.ndarray) -> np.ndarray:
    """Encode state indices as observations of the given ``kind`` (vectorized).

    - ``index``: the state itself, ``row * W + col``.
    - ``coords``: ``(row / (H - 1), col / (W - 1))`` as float32.
    - ``local``: ``coords`` followed by a 5 x 5 window around the cell: first 1 where the
      window meets land or the edge of the chart, then the expansion penalty divided by
      the innermost layer's (so 1 next to land, 0 in open water). 52 floats.
    - ``onehot``: a vector of length ``H * W`` with a 1 at the state.
    """
    states = np.asarray(states)
    if kind == "index":
        return states
    if kind == "onehot":
        out = np.zeros(states.shape + (model.n_states,), dtype=np.float32)
        np.put_along_axis(out, states[..., None], 1.0, axis=-1)
        return out
    if kind in ("coords", "local"):
        return _feature_table(model, kind)[states]
    raise ValueError(f"unknown observation encoding {kind!r}; choose one of {', '.join(OBSERVATIONS)}")


def _feature_table(model: PortModel, kind: str) -> np.ndarray:
    """Precomputed ``(S, D)`` float32 features of every state, cached on the model."""
    cache = model.__dict__.setdefault("_features", {})
    if kind not in cache:
        h, w = model.shape
        rr, cc = np.divmod(np.arange(model.n_states), w)
        coords = np.stack([rr / max(h - 1, 1), cc / max(w - 1, 1)], axis=1)
        if kind == "coords":
            cache[kind] = coords.astype(np.float32)
        else:
            k = PATCH_RADIUS
            blocked = np.pad(model.port_map.land, k, constant_values=True)
            scale = model.rewards.layer_penalty or 1.0
            pen = np.pad(model.penalty / scale, k, constant_values=0.0)
            offs = np.arange(-k, k + 1)
            wr = rr[:, None, None] + k + offs[None, :, None]
            wc = cc[:, None, None] + k + offs[None, None, :]
            patch = np.concatenate(
                [blocked[wr, wc].reshape(len(rr), -1), pen[wr, wc].reshape(len(rr), -1)], axis=1
            )
            cache[kind] = np.concatenate([coords, patch], axis=1).astype(np.float32)
    return cache[kind]


class PortDockingEnv(gym.Env):
    """Dock an unmanned surface vessel at its berth in a windy, cluttered port.

    ## Description
    The port is a grid of land and water (:class:`portdock.PortMap`) with start cells
    outside the harbour and a berth inside it, after Hou, Er & Liu. The vessel moves one
    cell per step. Wind zones push it downwind after each move; edge expansion surrounds
    land with graded penalty layers. See :mod:`portdock.world.model` for the exact dynamics.

    ## Action Space
    ``Discrete(4)``: 0 up (north), 1 down (south), 2 left (west), 3 right (east).

    ## Observation Space
    Chosen by ``observation`` (see :func:`portdock.world.env.encode`): ``"index"`` gives
    ``Discrete(H * W)``, the cell ``row * W + col``; ``"coords"`` a ``Box`` of the scaled
    row and column; ``"local"`` the coordinates plus a 5 x 5 window of obstacles and
    penalties (52 floats); ``"onehot"`` a one-hot vector of length ``H * W``.

    ## Rewards
    Every step ``rewards.step`` (default -0.1). Reaching the berth adds ``rewards.goal``
    (+10). Hitting land, by a move or by drift, adds ``rewards.collision`` (-10). A step
    that ends inside expansion layer ``k`` of ``d`` adds
    ``-rewards.layer_penalty * (d - k + 1) / d`` (innermost -0.5 by default); the berth is
    exempt. A step that ends in a collision or at the berth pays no layer penalty.

    ## Starting State
    One of ``port_map.starts``, uniformly, or the one chosen by
    ``reset(options={"start": i})`` (an index into the starts) or
    ``options={"start": (row, col)}`` (any water cell connected to the berth).

    ## Episode End
    Terminated on docking or collision (after a collision the vessel stays on the last
    water cell). Truncated by ``gymnasium.make``'s ``TimeLimit`` after
    ``DEFAULT_MAX_EPISODE_STEPS`` (400) steps unless another ``max_episode_steps`` is
    given. Moving off the chart leaves the vessel where it was.

    ## Information
    ``info["cell"]`` the ``(row, col)`` reached, ``info["event"]`` one of ``"moved"``,
    ``"docked"``, ``"collided"``.

    ## Arguments
    - ``port_map``: a :class:`portdock.PortMap`; ``None`` is the bundled marina.
    - ``wind``: ``"none"``, ``"low"``, ``"medium"``, ``"high"``, ``"mixed"`` (each zone
      its own level) or a :class:`portdock.world.wind.WindField`.
    - ``wind_direction``: ``"E"``, ``"S"``, ``"W"``, ``"N"`` for every zone, or ``None``
      for a seeded direction per zone.
    - ``wind_seed``, ``wind_zones``: seed and number of the Voronoi wind zones.
    - ``expansion_depth``: layers of edge expansion; ``None`` picks it from the wind and
      the port's complexity (:func:`portdock.world.expansion.choose_depth`).
    - ``observation``: the encoding above. ``rewards``: a :class:`portdock.world.model.Rewards`.
    - ``render_mode``: ``"ansi"`` (text) or ``"rgb_array"`` (an image of the grid).
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 8}

    def __init__(
        self,
        port_map: PortMap | None = None,
        wind: str | WindField = "none",
        wind_direction: str | None = None,
        wind_seed: int = 0,
        wind_zones: int = 4,
        expansion_depth: int | None = None,
        observation: str = "index",
        rewards: Rewards | None = None,
        render_mode: str | None = None,
    ):
        if port_map is None:
            port_map = bundled()
        if not isinstance(port_map, PortMap):
            raise TypeError(
                f"port_map must be a portdock.PortMap (or None for the bundled port), got "
                f"{type(port_map).__name__}; build one with PortMap.from_image/from_ascii/from_array"
            )
        if isinstance(wind, WindField):
            if wind_direction is not None:
                raise ValueError("wind_direction applies to a named wind level; a WindField has its own directions")
            field = wind
        else:
            check_level(wind, allow_mixed=True)
            field = WindField.random(port_map.shape, wind, wind_seed, wind_zones, wind_direction)
        if expansion_depth is None:
            expansion_depth = choose_depth(field.strongest(), complexity(port_map.land))
        if observation not in OBSERVATIONS:
            raise ValueError(
                f"unknown observation encoding {observation!r}; choose one of {', '.join(OBSERVATIONS)}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None")
        self.port_map = port_map
        self.observation = observation
        self.render_mode = render_mode
        self.model = PortModel(port_map, field, expansion_depth, rewards or Rewards())
        self.action_space = spaces.Discrete(4)
        n = self.model.n_states
        if observation == "index":
            self.observation_space = spaces.Discrete(n)
        else:
            dim = encode(self.model, observation, np.zeros(1, dtype=np.int64)).shape[-1]
            self.observation_space = spaces.Box(0.0, 1.0, shape=(dim,), dtype=np.float32)
        self._cell: tuple[int, int] | None = None

    @property
    def wind(self) -> WindField:
        """The wind field in force."""
        return self.model.wind

    @property
    def expansion_depth(self) -> int:
        """Number of edge-expansion layers in force."""
        return self.model.depth

    @property
    def cell(self) -> tuple[int, int] | None:
        """The vessel's current ``(row, col)``, ``None`` before the first reset."""
        return self._cell

    def _obs(self):
        s = self.model.state(self._cell)
        if self.observation == "index":
            return s
        return encode(self.model, self.observation, np.array([s]))[0]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: ``(observation, info)``. One uniform draw picks the start."""
        super().reset(seed=seed)
        u = self.np_random.random()
        starts = self.port_map.starts
        choice = (options or {}).get("start")
        if choice is None:
            self._cell = starts[min(int(u * len(starts)), len(starts) - 1)]
        elif isinstance(choice, (int, np.integer)):
            if not 0 <= choice < len(starts):
                raise ValueError(f"start index {choice} out of range: the map has {len(starts)} starts")
            self._cell = starts[int(choice)]
        else:
            cell = self.port_map.as_cell(choice, "start")
            if cell == self.port_map.goal:
                raise ValueError(f"start {cell} is the berth itself; choose another water cell")
            if not self.port_map.reachable()[cell]:
                raise ValueError(f"start {cell} has no water route to the berth {self.port_map.goal}")
            self._cell = cell
        return self._obs(), {"cell": self._cell, "event": "moved"}

    def step(self, action):
        """Move, drift, and return ``(observation, reward, terminated, truncated, info)``."""
        if self._cell is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0..3 ({', '.join(ACTION_NAMES)}), got {action!r}")
        u = self.np_random.random()
        self._cell, reward, terminated, event = self.model.simulate(self._cell, int(action), u)
        info = {"cell": self._cell, "event": EVENTS[event]}
        return self._obs(), float(reward), bool(terminated), False, info

    # -- rendering ------------------------------------------------------------------
    def render(self):
        """Text (``ansi``) or an RGB image (``rgb_array``) of the port and the vessel."""
        if self.render_mode == "ansi":
            return self._render_text()
        if self.render_mode == "rgb_array":
            return self._render_rgb()
        return None

    def _render_text(self) -> str:
        m = self.model
        grid = np.where(m.port_map.land, "#", np.where(m.layers > 0, "+", "."))
        grid[m.port_map.goal] = "G"
        if self._cell is not None:
            grid[self._cell] = "V"
        return "\n".join("".join(row) for row in grid) + "\n"

    def _render_rgb(self, scale: int = 8) -> np.ndarray:
        m = self.model
        water = np.array([40, 90, 160], dtype=np.float64)
        image = np.where(m.port_map.land[..., None], np.array([205, 195, 165.0]), water)
        if m.depth:
            shade = (m.depth - m.layers + 1) / m.depth * (m.layers > 0)
            image = image + shade[..., None] * (np.array([230, 120, 60.0]) - water) * 0.6
        image[m.port_map.goal] = (60, 200, 80)
        if self._cell is not None:
            image[self._cell] = (250, 230, 40)
        return np.kron(image.astype(np.uint8), np.ones((scale, scale, 1), dtype=np.uint8))


def time_limit(env) -> int:
    """The episode time limit of a (possibly wrapped) env: the tightest ``TimeLimit``
    around it, else :data:`DEFAULT_MAX_EPISODE_STEPS` (an unwrapped env or a model)."""
    limits, e = [], env
    while e is not None and not isinstance(e, PortModel):
        if getattr(e, "_max_episode_steps", None):
            limits.append(int(e._max_episode_steps))
        e = getattr(e, "env", None)
    return min(limits) if limits else DEFAULT_MAX_EPISODE_STEPS
