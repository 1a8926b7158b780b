"""Checkpoint files: a save killed half-way leaves nothing behind for long, loads are safe
and their errors never advise an unsafe load, missing entries are named."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import torch

from portdock import files
from portdock.learn import checkpoint
from portdock.learn.checkpoint import CheckpointError


def _dead_pid() -> int:
    """The id of a process that has exited."""
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(proc.stdout)


def test_stale_temporaries_are_removed_and_live_ones_kept(tmp_path):
    target = tmp_path / "agent.pt"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        made = {
            "dead": tmp_path / f".agent.pt.{_dead_pid()}.a1b2c3d4.tmp",
            "older version": tmp_path / ".agent.pt.q9w8e7r6.tmp",  # no process id in the name
            "live": tmp_path / f".agent.pt.{live.pid}.z9y8x7w6.tmp",
            "mine": tmp_path / f".agent.pt.{os.getpid()}.m1n2b3v4.tmp",
            "other file": tmp_path / ".route.json.12.abcd.tmp",
            "user's": tmp_path / "agent.pt.tmp",
        }
        for path in made.values():
            path.write_bytes(b"x")
        removed = files.remove_stale_temporaries(target)
        assert sorted(removed) == sorted([made["dead"], made["older version"]])
        assert all(made[k].exists() for k in ("live", "mine", "other file", "user's"))
    finally:
        live.kill()
        live.wait()
    assert files.remove_stale_temporaries(tmp_path / "missing" / "agent.pt") == []


def test_a_save_killed_half_way_leaves_the_old_file_and_its_leftover_goes_next_time(tmp_path):
    target = tmp_path / "agent.pt"
    checkpoint.save({"kind": "x", "w": torch.zeros(3)}, target)
    good = target.read_bytes()
    # a writer that stops half-way through its temporary file, until it is killed
    child = textwrap.dedent(f"""
        import time
        from portdock import files
        def write(f):
            f.write(b"half a checkpoint")
            f.flush()
            time.sleep(60)
        files.atomic_write({str(target)!r}, write)
    """)
    proc = subprocess.Popen([sys.executable, "-c", child])
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(f".agent.pt.{proc.pid}.*.tmp")):
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    leftovers = list(tmp_path.glob(".agent.pt.*.tmp"))
    assert len(leftovers) == 1 and target.read_bytes() == good  # the kill left one; the old file is whole
    checkpoint.save({"kind": "x", "w": torch.ones(3)}, target)  # the next save of it clears it away
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agent.pt"]
    assert torch.equal(checkpoint.load(target, "x")["w"], torch.ones(3))


def test_load_errors_never_advise_an_unsafe_load(tmp_path):
    unsafe = tmp_path / "unsafe.pt"
    torch.save({"kind": "x", "w": np.zeros(3)}, unsafe)  # a numpy array needs the unsafe unpickler
    with pytest.raises(CheckpointError) as info:
        checkpoint.load(unsafe, "x")
    message = str(info.value)
    assert "safe load refuses" in message and "numpy" in message
    assert "weights_only" not in message and "Weights only" not in message
    with pytest.raises(CheckpointError) as info:
        checkpoint.save({"kind": "x", "w": np.zeros(3)}, tmp_path / "new.pt")
    assert "weights_only" not in str(info.value) and not (tmp_path / "new.pt").exists()
    (tmp_path / "junk.pt").write_bytes(b"PK\x03\x04junk")
    with pytest.raises(CheckpointError, match="not a readable checkpoint") as info:
        checkpoint.load(tmp_path / "junk.pt", "x")
    assert "\n" not in str(info.value) and "weights_only" not in str(info.value)
    with pytest.raises(CheckpointError, match="is a folder"):
        checkpoint.load(tmp_path, "x")


def test_load_names_the_entries_a_checkpoint_lacks(tmp_path):
    path = checkpoint.save({"kind": "x", "w": torch.zeros(3)}, tmp_path / "a.pt")
    assert set(checkpoint.load(path, "x", keys=("kind", "w"))) == {"kind", "w"}
    with pytest.raises(CheckpointError, match=r"lacks the entries \['optimizer', 'replay'\]"):
        checkpoint.load(path, "x", keys=("w", "optimizer", "replay"))


def test_atomic_text_writes_leave_no_temporary(tmp_path):
    path = files.atomic_write_text(tmp_path / "deep" / "run.json", "{}")
    assert path.read_text() == "{}" and sorted(p.name for p in path.parent.iterdir()) == ["run.json"]
