"""Known answers for the map-reading Q-network (portdock.learn.mapnet) and its zero-shot results file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, PortMap, exact, world
from portdock.exact.evaluation import Scorer
from portdock.learn.mapnet import CHANNELS, REACH, MapNetConfig, MapQNet, chart_channels, fit_ports, move_targets
from portdock.provenance import source_hash

ROOT = Path(__file__).resolve().parents[1]


def test_moves_go_to_the_neighbour_and_stay_put_at_the_edge():
    # a 2 x 3 chart, cells 0 1 2 / 3 4 5; actions up, down, left, right
    np.testing.assert_array_equal(move_targets((2, 3)), [[0, 1, 2, 0, 1, 2], [3, 4, 5, 3, 4, 5],
                                                          [0, 0, 1, 3, 3, 4], [1, 2, 2, 4, 5, 5]])


def test_the_chart_channels_are_the_map_the_penalties_and_the_wind_padded_outside():
    pm = PortMap.from_ascii("""
        S....
        .##..
        ...G.
        """)
    model = PortDockingEnv(pm, wind="medium", wind_seed=0, expansion_depth=1).unwrapped.model
    x = chart_channels(model)
    h, w = pm.shape
    assert x.shape == (len(CHANNELS), h + 2 * REACH, w + 2 * REACH) and x.dtype == np.float32
    inner = x[:, REACH:-REACH, REACH:-REACH]
    np.testing.assert_array_equal(inner[0], 1.0)
    np.testing.assert_array_equal(inner[1], pm.land)
    assert inner[2].sum() == 1.0 and inner[2][pm.goal] == 1.0
    np.testing.assert_allclose(inner[3], model.penalty / 50.0 if model.rewards.collision == -50 else
                               model.penalty / abs(model.rewards.collision))
    np.testing.assert_allclose(inner[4:7].sum(axis=0), 1.0)  # the drift's probabilities
    assert np.count_nonzero(x[:, :REACH]) == 0 and np.count_nonzero(x[:, :, -REACH:]) == 0  # nothing outside


def test_one_network_serves_ports_of_any_size():
    net = MapQNet(MapNetConfig(hidden=8))
    for shape in ((5, 7), (20, 28)):
        pm = world.generate(3, 20, 28) if shape == (20, 28) else PortMap.from_ascii(
            "S......\n.......\n..##...\n...G...\n.......")
        model = PortDockingEnv(pm, wind="low", wind_seed=1, expansion_depth=0).unwrapped.model
        q = net(torch.as_tensor(chart_channels(model)), 0.99, 5)
        assert q.shape == (4, *model.shape) and torch.isfinite(q).all()


def test_the_network_can_represent_a_ports_answer_by_regression():
    """Before it is tried anywhere else: fitted to one generated port's Q*, its greedy policy there is near-optimal."""
    from portdock.learn import improved

    env = improved.paper_task(world.generate(20_000, 20, 28))
    model = env.unwrapped.model
    q_star = exact.q_value_iteration(env.unwrapped, 0.99)
    net, losses = fit_ports([(chart_channels(model), q_star, model.water_states())],
                            MapNetConfig(steps=300), progress=False)
    assert np.mean(losses[-20:]) < np.mean(losses[:20])
    with torch.no_grad():
        q = net(torch.as_tensor(chart_channels(model)), 0.99, 96).reshape(4, -1).T.numpy()
    assert Scorer(env.unwrapped, horizon=400)(q.argmax(axis=1)).near_optimal
    with pytest.raises(ValueError, match="at least one"):
        fit_ports([], progress=False)


def test_the_zero_shot_results_were_computed_by_this_network():
    path = ROOT / "benchmarks" / "results" / "zero_shot.json"
    if not path.exists():
        pytest.skip("benchmarks/results/zero_shot.json is not there yet: python benchmarks/zero_shot.py")
    data = json.loads(path.read_text())
    assert data["mapnet_hash"] == source_hash(("learn/mapnet",)), "the network changed: run the command again"
    assert data["source_hash"] == source_hash(), "the learning code changed: run the command again"
