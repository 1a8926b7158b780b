"""portdock.learn.state: a DQN checkpoint continues the run exactly; bad files fail clearly."""

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, PortMap
from portdock.learn.checkpoint import CheckpointError
from portdock.learn.dqn import DQN

from dqn_cases import small_env, strip_timing, TINY


def test_checkpoint_round_trip_resumes_to_the_identical_history(tmp_path):
    env = small_env()
    straight = DQN(env, TINY, seeds=[0, 1]).run(progress=False)
    first = DQN(env, TINY, seeds=[0, 1])
    first.run(until=1_000, progress=False, checkpoint_path=tmp_path / "agent.pt")
    resumed = DQN.load(tmp_path / "agent.pt", env)
    assert resumed.step == 1_000
    rest = resumed.run(progress=False)
    for a, b in zip(straight, rest):
        assert strip_timing(a) == strip_timing(b)


def test_the_table_network_with_sgd_resumes_to_the_identical_history(tmp_path):
    import dataclasses

    env = small_env()
    cfg = dataclasses.replace(TINY, network="table", hidden=(), optimizer="sgd", learning_rate=8.0,
                              huber_delta=100.0)
    straight = DQN(env, cfg, seeds=[0, 1]).run(progress=False)
    first = DQN(env, cfg, seeds=[0, 1])
    first.run(until=1_000, progress=False, checkpoint_path=tmp_path / "agent.pt")
    resumed = DQN.load(tmp_path / "agent.pt", env)
    assert resumed.config.network == "table" and resumed.optimizer.state_dict().keys() == {"lr", "step_count"}
    rest = resumed.run(progress=False)
    for a, b in zip(straight, rest):
        assert strip_timing(a) == strip_timing(b)
    assert straight[0]["eval/score"] != straight[1]["eval/score"]  # two learners, not one copied


def test_bad_checkpoints_raise_clear_errors_and_never_clobber_the_last_good_one(tmp_path, monkeypatch):
    env = small_env()
    agent = DQN(env, TINY, seeds=[0])
    path = agent.save(tmp_path / "agent.pt")
    good = path.read_bytes()
    # another map
    other = PortDockingEnv(PortMap.from_ascii("S..\n...\n..G"), wind="none", expansion_depth=0)
    with pytest.raises(CheckpointError, match="another task"):
        DQN.load(path, other)
    # a truncated file
    bad = tmp_path / "bad.pt"
    bad.write_bytes(good[: len(good) // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        DQN.load(bad, env)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        DQN.load(tmp_path / "missing.pt", env)
    # a save that fails half-way leaves the previous checkpoint intact
    def failing_save(obj, f):
        f.write(b"partial")
        raise OSError("disk full")
    monkeypatch.setattr(torch, "save", failing_save)
    with pytest.raises(OSError, match="disk full"):
        agent.save(path)
    assert path.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.pt", "bad.pt"]


def test_checkpoint_files_refuse_unloadable_states_and_get_a_normal_mode(tmp_path):
    import os

    from portdock.learn import checkpoint

    path = checkpoint.save({"kind": "x", "weights": torch.zeros(3)}, tmp_path / "a.pt")
    good = path.read_bytes()
    mask = os.umask(0o022)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask  # as open() would make it, not private
    # a state that torch.load(weights_only=True) would refuse is refused when saving, and the
    # last good file stays
    with pytest.raises(CheckpointError, match="would not load back safely"):
        checkpoint.save({"kind": "x", "weights": np.zeros(3)}, path)
    assert path.read_bytes() == good and [p.name for p in tmp_path.iterdir()] == ["a.pt"]
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        checkpoint.load(empty, "x")
