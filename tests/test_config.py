"""portdock.learn.config and presets: the bootstrapped target as one field, torch-free configs."""

import json
import subprocess
import sys

import pytest

import dataclasses

from portdock.learn.config import DQNConfig
from portdock.learn.presets import book_config
from portdock.learn.targets import TARGETS

from dqn_cases import TINY


def test_the_target_is_one_field():
    assert DQNConfig().target == "double"  # the paper's learner by default
    assert not any(f.name in ("double", "target_network") for f in dataclasses.fields(DQNConfig))
    for name in TARGETS:
        assert DQNConfig(target=name).target == name
        assert book_config(target=name).target == name
    with pytest.raises(ValueError, match="target must be one of 'double', 'dqn', 'none', got 'triple'"):
        DQNConfig(target="triple")


def test_stored_configs_store_the_target():
    """Checkpoints, results files and --config files store `target`, and round-trip."""
    cfg = book_config(target="dqn")
    data = json.loads(cfg.to_json())
    assert data["target"] == "dqn" and "double" not in data and "target_network" not in data
    assert DQNConfig.from_json(cfg.to_json()) == cfg


@pytest.mark.parametrize("double, network, target", [(True, True, "double"), (False, True, "dqn"),
                                                     (False, False, "none"), (True, False, "none")])
def test_configs_stored_before_the_target_was_one_field_still_load(double, network, target):
    """The JSON of older checkpoints and results files (its booleans ``double`` and ``target_network``)."""
    data = json.loads(book_config().to_json())
    del data["target"]
    data.update(double=double, target_network=network)
    assert DQNConfig.from_json(json.dumps(data)) == book_config(target=target)


def test_config_and_presets_load_without_torch():
    code = ("import sys; import portdock.learn.config, portdock.learn.presets; "
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("field, value, message", [
    ("epsilon", "cosine", "epsilon must be one of 'linear', 'exponential', 'paper', got 'cosine'"),
    ("batch_size", 0, "batch_size must be an integer >= 1, got 0"),
    ("gamma", 1.5, r"gamma must be in \[0, 1\], got 1.5"),
    ("beta_end", float("nan"), "beta_end must be a finite number, got nan"),
])
def test_a_bad_field_is_named_in_one_line(field, value, message):
    with pytest.raises(ValueError, match=message):
        DQNConfig(**{field: value})


def test_config_validation_and_json_round_trip():
    with pytest.raises(ValueError, match="epsilon"):
        DQNConfig(epsilon="cosine")
    with pytest.raises(ValueError, match="gamma"):
        DQNConfig(gamma=1.5)
    # values that would train silently wrong (a negative clip flips the gradient, a negative
    # rate climbs the loss) or fail only later are refused up front, naming the field
    for field, value in [("max_grad_norm", -1.0), ("learning_rate", -1e-3), ("huber_delta", 0.0),
                         ("updates_per_iteration", 0), ("epsilon_fraction", -1.0), ("learning_starts", -5),
                         ("batch_size", 2.5), ("batch_size", "32"), ("beta_end", -0.1), ("hidden", 5),
                         ("epsilon_end", 1.5), ("epsilon_start", 0.0), ("target", 1), ("features", "pixels"),
                         ("learning_rate", float("nan"))]:
        with pytest.raises(ValueError, match=field):
            DQNConfig(**{field: value})
    with pytest.raises(ValueError, match="0 < epsilon_end < epsilon_start"):
        DQNConfig(epsilon="exponential", epsilon_start=0.05, epsilon_end=0.05)
    assert DQNConfig(hidden=[8, 8]).hidden == (8, 8)  # a list (from JSON) is stored as a tuple
    cfg = dataclasses.replace(TINY, hidden=(16,), beta_end=1.0)
    assert DQNConfig.from_json(cfg.to_json()) == cfg


def test_every_schedule_starts_at_epsilon_start_and_ends_at_epsilon_end():
    for kind in ("linear", "exponential", "paper"):
        cfg = DQNConfig(epsilon=kind, epsilon_start=0.3, epsilon_end=0.05, epsilon_fraction=0.5, total_steps=1_000)
        schedule = cfg.epsilon_schedule()
        assert float(schedule(0)) == pytest.approx(0.3, rel=1e-12), kind
        assert float(schedule(500)) == pytest.approx(0.05, rel=1e-9), kind
