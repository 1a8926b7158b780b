"""Bad input to ``python -m portdock``: one line, exit status 2, and nothing already written changes.

Every case below is a flag, file or value a user might get wrong. Each test checks the
exit status (2), that stderr is exactly one line starting ``portdock: error:`` that names
what is wrong, that no file in the working folder was created, changed or removed, and
that the error came before any exact planning or training (both are replaced by stubs that
fail the test if they run). Add a case here whenever a new bad input is found.

Run as a script (``python tests/test_bad_input.py``) it runs every case as its own
``python -m portdock`` process and prints the seconds each takes to its error;
``python tests/test_bad_input.py experiment`` times only the cases whose id holds that word.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from conftest import serpentine

from portdock.cli import main

#: A tiny learner, so that the runs the tests make take a second or two.
TINY = {"network": "mlp", "hidden": [8], "n_envs": 4, "batch_size": 16, "learning_starts": 64, "eval_every": 500,
        "buffer_size": 2000, "updates_per_iteration": 1}
ROOT = Path(__file__).resolve().parents[1]


# -- what the cases need ---------------------------------------------------------------
def _write(path: Path, data) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


def _image(path: Path, height: int = 200, width: int = 300, land_rows: int = 60, value=None, noise=False) -> Path:
    """A PNG port: bright land along the top, dark water below (or one gray ``value``)."""
    from PIL import Image, ImageDraw

    img = Image.new("L", (width, height), 20 if value is None else value)
    if value is None:
        ImageDraw.Draw(img).rectangle([0, 0, width - 1, land_rows - 1], fill=230)
    if noise:  # texture, so that the file is large and half of it is clearly cut short
        pixels = np.asarray(img, dtype=np.int16) + np.random.default_rng(0).integers(-10, 10, (height, width))
        img = Image.fromarray(pixels.clip(0, 255).astype(np.uint8))
    path.parent.mkdir(parents=True, exist_ok=True)
    img.save(path, compress_level=1)
    return path


def _half(path: Path) -> bytes:
    data = path.read_bytes()
    path.unlink()
    return data[: len(data) // 2]


@dataclass
class Setup:
    """The working folder of one case, and a finished tiny run to resume from."""

    root: Path
    trained: Path | None

    def file(self, name: str, data) -> str:
        return str(_write(self.root / name, data))

    def config(self, fields, name: str = "config.json") -> str:
        return self.file(name, json.dumps(fields))

    def run(self) -> str:
        """A copy of the trained run's folder (agent.pt and run.json)."""
        if self.trained is None:
            pytest.skip("needs the trained run")
        dest = self.root / "run"
        if not dest.exists():
            shutil.copytree(self.trained, dest)
        return str(dest)


@dataclass
class Case:
    """One bad input: ``make(setup)`` writes what it needs and returns the argv."""

    id: str
    make: Callable[[Setup], list]
    expect: tuple


def case(id, expect, make):
    return Case(id, make, (expect,) if isinstance(expect, str) else tuple(expect))


TRAIN = ["train", "--map", "training", "--no-progress"]
PLAN = ["plan", "--map", "training", "--no-progress"]


EXPERIMENT = ["experiment", "paper", "--no-progress", "--out", "r.json"]


def _results(s: Setup, data) -> list:
    """An experiment command over the results file ``r.json`` holding ``data``."""
    s.file("r.json", data if isinstance(data, (str, bytes)) else json.dumps(data))
    return list(EXPERIMENT)


def _beside_results(s: Setup, name: str, data) -> list:
    """An experiment command over ``r.json``, with ``name`` (under ``r.json.ckpt``, its units'
    checkpoints) holding ``data``."""
    s.file(name, data)
    return list(EXPERIMENT)


def _resume(s: Setup, *more):
    return [*TRAIN, "--checkpoint-dir", s.run(), "--resume", *more]


def _missing_key(s: Setup):
    import torch

    state = torch.load(Path(s.run()) / "agent.pt", weights_only=True)
    del state["optimizer"]
    torch.save(state, s.root / "run" / "agent.pt")
    return _resume(s, "--steps", "5000")


def _unsafe_pickle(s: Setup):
    import torch

    run = Path(s.run())
    torch.save({"kind": "portdock.learn.dqn", "weights": np.zeros(3)}, run / "agent.pt")  # a numpy array: not safe
    return _resume(s, "--steps", "5000")


def _other_task(s: Setup):
    return ["train", "--map", "training", "--wind", "high", "--no-progress", "--checkpoint-dir", s.run(), "--resume",
            "--steps", "5000"]


def _unwritable(s: Setup):
    folder = s.root / "locked"
    folder.mkdir()
    folder.chmod(0o500)
    return [*TRAIN, "--checkpoint-dir", str(folder / "run")]


CASES = [
    # -- flags ---------------------------------------------------------------------------
    case("seed-negative", "argument --seed", lambda s: [*PLAN, "--seed", "-1"]),
    case("seed-overflow", "argument --seed", lambda s: [*PLAN, "--seed", str(2**64)]),
    case("seed-not-a-number", "argument --seed", lambda s: [*PLAN, "--seed", "one"]),
    case("wind-seed-overflow", "argument --wind-seed", lambda s: [*PLAN, "--wind-seed", str(2**70)]),
    case("steps-zero", "argument --steps", lambda s: [*PLAN, "--steps", "0"]),
    case("steps-fraction", "argument --steps", lambda s: [*PLAN, "--steps", "1e4"]),
    case("steps-overflow", "argument --steps", lambda s: [*PLAN, "--steps", str(10**30)]),
    case("checkpoint-every-negative", "argument --checkpoint-every",
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--checkpoint-every", "-5"]),
    case("start-not-a-cell", "argument --start", lambda s: [*PLAN, "--start", "not-a-cell"]),
    case("start-negative", "argument --start", lambda s: [*PLAN, "--start=-1,3"]),
    case("start-on-land", ("--start", "on land"), lambda s: [*PLAN, "--start", "0,0"]),
    case("start-off-the-grid", ("--start", "off the grid"), lambda s: [*PLAN, "--start", "99,99"]),
    case("goal-on-land", ("--goal", "on land"), lambda s: [*PLAN, "--goal", "0,0"]),
    case("start-is-the-berth", ("--start", "berth itself"), lambda s: [*PLAN, "--start", "4,8"]),
    case("wind-unknown", ("argument --wind", "gale"), lambda s: [*PLAN, "--wind", "gale"]),
    case("wind-direction-unknown", "argument --wind-direction", lambda s: [*PLAN, "--wind-direction", "NE"]),
    case("collision-nan", ("argument --collision", "finite"), lambda s: [*PLAN, "--collision", "nan"]),
    case("collision-minus-inf", ("argument --collision", "finite"), lambda s: [*PLAN, "--collision=-inf"]),
    case("collision-positive", ("--collision", "negative"), lambda s: [*PLAN, "--collision", "5"]),
    case("collision-zero", ("--collision", "negative"), lambda s: [*PLAN, "--collision", "0"]),
    case("collision-text", "argument --collision", lambda s: [*PLAN, "--collision", "big"]),
    case("min-clearance-nan", ("argument --min-clearance", "finite"), lambda s: [*PLAN, "--min-clearance", "nan"]),
    case("min-clearance-negative", "--min-clearance must be >= 0", lambda s: [*PLAN, "--min-clearance", "-1"]),
    case("min-clearance-too-large", ("--min-clearance 3", "or less"), lambda s: [*PLAN, "--min-clearance", "3"]),
    case("block-zero", "argument --block", lambda s: [*PLAN, "--block", "0"]),
    case("expansion-negative", "argument --expansion", lambda s: [*PLAN, "--expansion", "-1"]),
    case("episode-limit-zero", "argument --max-episode-steps", lambda s: [*PLAN, "--max-episode-steps", "0"]),
    case("episode-limit-too-short", ("6-step episode limit", "--max-episode-steps 32"),
         lambda s: [*PLAN, "--max-episode-steps", "6"]),
    case("berth-beyond-the-default-limit", ("400-step episode limit", "--max-episode-steps"),
         lambda s: ["plan", "--map", s.file("snake.txt", serpentine(450)), "--no-progress"]),
    case("threads-zero", "argument --threads", lambda s: [*PLAN, "--threads", "0"]),
    case("max-cells-zero", "argument --max-cells", lambda s: [*PLAN, "--max-cells", "0"]),
    case("unknown-command", "invalid choice", lambda s: ["fly"]),
    case("unknown-flag", "unrecognized arguments", lambda s: [*PLAN, "--speed", "3"]),
    # -- output paths -------------------------------------------------------------------
    case("json-is-a-folder", ("--json", "is a folder"), lambda s: [*PLAN, "--json", str(_mkdir(s, "out"))]),
    case("json-under-a-file", ("--json", "is a file, not a folder"),
         lambda s: [*PLAN, "--json", s.file("notes.txt", "x") + "/route.json"]),
    case("out-is-a-folder", ("--out", "is a folder"), lambda s: [*PLAN, "--out", str(_mkdir(s, "figs"))]),
    case("out-under-a-file", ("--out", "is a file, not a folder"),
         lambda s: [*PLAN, "--out", s.file("notes.txt", "x") + "/deep/route.png"]),
    case("out-without-a-figure-suffix", ("--out", ".png"), lambda s: [*PLAN, "--out", "route"]),
    case("json-is-the-map", ("--json", "--map"),
         lambda s: ["plan", "--map", s.file("port.txt", "S.G\n..."), "--json", str(s.root / "port.txt")]),
    case("json-is-out", ("--out", "--json"), lambda s: [*PLAN, "--out", "a.png", "--json", "a.png"]),
    case("checkpoint-dir-is-a-file", ("--checkpoint-dir", "is a file"),
         lambda s: [*TRAIN, "--checkpoint-dir", s.file("notes.txt", "x")]),
    case("checkpoint-dir-under-a-file", ("--checkpoint-dir", "is a file, not a folder"),
         lambda s: [*TRAIN, "--checkpoint-dir", s.file("notes.txt", "x") + "/run"]),
    case("train-json-is-a-folder", ("--json", "is a folder"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--json", str(_mkdir(s, "out"))]),
    case("resume-without-a-folder", "--resume needs --checkpoint-dir", lambda s: [*PLAN, "--resume"]),
    case("resume-without-a-checkpoint", ("--resume", "no checkpoint"),
         lambda s: [*TRAIN, "--checkpoint-dir", str(_mkdir(s, "empty")), "--resume"]),
    case("new-run-over-a-checkpoint", "pass --resume", lambda s: [*TRAIN, "--checkpoint-dir", s.run()]),
    case("agent-pt-is-a-folder", "agent.pt is a folder",
         lambda s: [*TRAIN, "--checkpoint-dir", str(_mkdir(s, "run/agent.pt").parent)]),
    # -- map files ------------------------------------------------------------------------
    case("map-missing", ("--map", "no map file"), lambda s: ["plan", "--map", "no_such_map.txt"]),
    case("map-is-a-folder", ("--map", "is a folder"), lambda s: ["plan", "--map", str(_mkdir(s, "maps"))]),
    case("ascii-empty", ("port.txt", "empty"), lambda s: ["plan", "--map", s.file("port.txt", "\n\n")]),
    case("ascii-ragged", ("port.txt", "differ in length", "row 1"),
         lambda s: ["plan", "--map", s.file("port.txt", "S..G\n...\n....")]),
    case("ascii-unknown-characters", ("port.txt", "unknown characters"),
         lambda s: ["plan", "--map", s.file("port.txt", "S.x.G")]),
    case("ascii-two-berths", ("port.txt", "exactly one 'G'"), lambda s: ["plan", "--map", s.file("port.txt", "S.G.G")]),
    case("ascii-no-start", ("port.txt", "at least one start"), lambda s: ["plan", "--map", s.file("port.txt", "..G")]),
    case("ascii-no-water-route", ("port.txt", "no 4-connected water route"),
         lambda s: ["plan", "--map", s.file("port.txt", "S#G\n.#.")]),
    case("ascii-not-utf8", ("port.txt", "not UTF-8 text", "0xe9"),
         lambda s: ["plan", "--map", s.file("port.txt", "S.G\n..\xe9\n".encode("latin-1"))]),
    case("ascii-utf16", ("port.txt", "UTF-16"),
         lambda s: ["plan", "--map", s.file("port.txt", "S.G".encode("utf-16"))]),
    case("ascii-too-large", ("500 x 500", "--max-cells", "larger (fewer) cells"),
         lambda s: ["plan", "--map", s.file("big.txt", "S" + "." * 499 + "\n" + ("." * 500 + "\n") * 498
                                             + "." * 499 + "G")]),
    case("image-truncated", ("port.png", "truncated"),
         lambda s: ["plan", "--map", s.file("port.png", _half(_image(s.root / "whole.png", noise=True))),
                    "--start", "39,5", "--goal", "20,30", "--block", "5"]),
    case("image-not-an-image", ("port.png", "not an image"),
         lambda s: ["plan", "--map", s.file("port.png", b"\x89PNG but not really"), "--start", "1,1", "--goal", "2,2"]),
    case("image-without-start", ("--start", "--goal"), lambda s: ["plan", "--map", str(_image(s.root / "port.png"))]),
    case("image-too-large", ("800 x 800", "--block 20", "400 x 400"),
         lambda s: ["plan", "--map", str(_image(s.root / "huge.png", 8000, 8000, 3000)), "--start", "790,10",
                    "--goal", "500,500"]),
    case("image-smaller-than-a-block", ("--block", "smaller than one cell"),
         lambda s: ["plan", "--map", str(_image(s.root / "port.png")), "--start", "1,1", "--goal", "2,2",
                    "--block", "500"]),
    case("image-one-gray-level", ("port.png", "single gray level"),
         lambda s: ["plan", "--map", str(_image(s.root / "port.png", value=128)), "--start", "1,1", "--goal", "2,2"]),
    case("image-start-on-land", ("--start", "on land"),
         lambda s: ["plan", "--map", str(_image(s.root / "port.png")), "--start", "0,0", "--goal", "15,15"]),
    # -- config files ---------------------------------------------------------------------
    case("config-missing", ("--config", "no config file"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", "nope.json"]),
    case("config-not-json", ("--config", "cannot read"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.file("c.json", "{batch_size: 3")]),
    case("config-a-list", ("--config", "one JSON object"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config([1, 2])]),
    case("config-unknown-field", ("--config", "unknown config field 'batchsize' (did you mean 'batch_size'?)"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"batchsize": 3})]),
    case("config-wrong-type", ("--config", "batch_size must be an integer"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"batch_size": "32"})]),
    case("config-wrong-value", ("--config", "max_grad_norm must be positive"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"max_grad_norm": -1})]),
    case("config-hidden-not-a-list", ("--config", "hidden must be a tuple"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"hidden": 5})]),
    case("config-unknown-network", ("--config", "network must be one of 'mlp', 'table'", "'cnn'"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"network": "cnn"})]),
    case("config-table-with-hidden-layers", ("--config", "the table network has no hidden layers"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"hidden": [8]})]),
    case("potential-unknown", ("--potential", "invalid choice"), lambda s: [*TRAIN, "--checkpoint-dir", "run",
                                                                           "--potential", "oracle"]),
    case("config-replay-too-large", ("--config", "buffer_size", "available"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.config({"buffer_size": 10**12})]),
    case("config-not-utf8", ("--config", "cannot read"),
         lambda s: [*TRAIN, "--checkpoint-dir", "run", "--config", s.file("c.json", b'{"hidden": "\xff"}')]),
    # -- checkpoints to resume ------------------------------------------------------------
    case("checkpoint-empty", "not a readable checkpoint",
         lambda s: [*TRAIN, "--checkpoint-dir", str(_write(s.root / "run" / "agent.pt", b"").parent), "--resume"]),
    case("checkpoint-garbage", "not a readable checkpoint",
         lambda s: [*TRAIN, "--checkpoint-dir", str(_write(s.root / "run" / "agent.pt", b"PK\x03\x04junk").parent),
                    "--resume"]),
    case("checkpoint-unsafe-objects", ("not a readable checkpoint", "safe load refuses"), _unsafe_pickle),
    case("checkpoint-missing-entry", ("lacks the entries", "optimizer"), _missing_key),
    case("checkpoint-of-another-task", "another task", _other_task),
    case("resume-with-another-seed", ("--seed 3", "contradicts the checkpoint", "seed 0"),
         lambda s: _resume(s, "--seed", "3", "--steps", "5000")),
    case("resume-with-another-preset", ("--preset", "contradicts the checkpoint"),
         lambda s: _resume(s, "--preset", "large", "--steps", "5000")),
    case("resume-with-another-config", ("--config", "batch_size=32", "contradicts the checkpoint"),
         lambda s: _resume(s, "--config", s.config({**TINY, "batch_size": 32}), "--steps", "5000")),
    case("resume-with-another-episode-limit", ("--max-episode-steps", "max_episode_steps=500"),
         lambda s: _resume(s, "--max-episode-steps", "500", "--steps", "5000")),
    case("resume-a-finished-run", ("already trained to", "--steps above"), lambda s: _resume(s)),
    # -- the experiment command -----------------------------------------------------------
    case("experiment-seeds-overflow", ("--seeds must be a positive", "at most 1 000 000", "99999999999999999999"),
         lambda s: [*EXPERIMENT, "--seeds", "99999999999999999999"]),
    case("experiment-seeds-zero", "--seeds must be a positive", lambda s: [*EXPERIMENT, "--seeds", "0"]),
    case("experiment-seeds-negative", ("--seeds must be a positive", "got -3"),
         lambda s: [*EXPERIMENT, "--seeds", "-3"]),
    case("experiment-seeds-not-a-number", "argument --seeds", lambda s: [*EXPERIMENT, "--seeds", "1.5"]),
    case("experiment-seeds-beyond-memory", ("--seeds 1000000", "available", "lower --seeds"),
         lambda s: [*EXPERIMENT, "--seeds", "1000000"]),
    case("experiment-members-beyond-memory", ("--members 1000000", "available", "lower --members"),
         lambda s: [*EXPERIMENT, "--arms", "improved", "--members", "1000000"]),
    case("experiment-members-one", ("--members", "from 2"), lambda s: [*EXPERIMENT, "--members", "1"]),
    case("experiment-populations-zero", "--populations must be a positive",
         lambda s: [*EXPERIMENT, "--populations", "0"]),
    case("experiment-populations-overflow", ("--populations", "at most 1 000"),
         lambda s: [*EXPERIMENT, "--populations", str(2**80)]),
    case("experiment-budget-zero", "--budget must be a positive", lambda s: [*EXPERIMENT, "--budget", "0"]),
    case("experiment-budget-negative", "--budget must be a positive", lambda s: [*EXPERIMENT, "--budget=-100"]),
    case("experiment-checkpoint-every-zero", "--checkpoint-every must be a positive",
         lambda s: [*EXPERIMENT, "--checkpoint-every", "0"]),
    case("experiment-checkpoint-every-negative", "--checkpoint-every must be a positive",
         lambda s: [*EXPERIMENT, "--checkpoint-every=-5"]),
    case("experiment-quick-with-seeds-zero", ("--quick", "--seeds"), lambda s: [*EXPERIMENT, "--quick", "--seeds", "0"]),
    case("experiment-quick-with-seeds-negative", ("--quick", "--seeds"),
         lambda s: [*EXPERIMENT, "--quick", "--seeds=-3"]),
    case("experiment-quick-with-members", ("--quick", "--members"), lambda s: [*EXPERIMENT, "--quick", "--members", "1"]),
    case("experiment-quick-with-populations", ("--quick", "--populations"),
         lambda s: [*EXPERIMENT, "--quick", "--populations", "0"]),
    case("experiment-quick-with-valid-seeds", ("--quick sets --seeds 3", "drop --quick"),
         lambda s: [*EXPERIMENT, "--seeds", "5", "--quick"]),
    case("experiment-arms-empty", ("--arms", "selects no arm"), lambda s: [*EXPERIMENT, "--arms", ","]),
    case("experiment-arms-blank", ("--arms", "selects no arm"), lambda s: [*EXPERIMENT, "--arms", ""]),
    case("experiment-arms-twice", ("--arms", "dqn 2 times"), lambda s: [*EXPERIMENT, "--arms", "dqn,ddqn,dqn"]),
    case("experiment-arm-unknown", ("--arms", "unknown learner 'ppo'"), lambda s: [*EXPERIMENT, "--arms", "dqn,ppo"]),
    case("experiment-seeds-without-a-baseline-arm", ("--seeds", "drop --seeds"),
         lambda s: [*EXPERIMENT, "--arms", "improved", "--seeds", "3"]),
    case("experiment-members-without-improved", ("--members", "add improved"),
         lambda s: [*EXPERIMENT, "--arms", "dqn", "--members", "4"]),
    case("experiment-populations-without-improved", ("--populations", "add improved"),
         lambda s: [*EXPERIMENT, "--arms", "ddqn_per", "--populations", "3"]),
    case("experiment-potential-unknown", "argument --potential", lambda s: [*EXPERIMENT, "--potential", "wind"]),
    case("experiment-epsilon-unknown", "argument --epsilon", lambda s: [*EXPERIMENT, "--epsilon", "cosine"]),
    case("experiment-unknown", "argument name", lambda s: ["experiment", "fig4", "--out", "r.json"]),
    case("experiment-unknown-flag", "unrecognized arguments", lambda s: [*EXPERIMENT, "--steps", "10"]),
    case("experiment-out-is-a-folder", ("--out", "is a folder", "paper_experiment.json"),
         lambda s: ["experiment", "paper", "--out", str(_mkdir(s, "results"))]),
    case("experiment-out-under-a-file", ("--out", "is a file, not a folder"),
         lambda s: ["experiment", "paper", "--out", s.file("notes.txt", "x") + "/r.json"]),
    case("experiment-out-empty", ("--out", "give a file name"), lambda s: ["experiment", "paper", "--out", ""]),
    case("experiment-out-corrupt", ("--out r.json", "cannot read"), lambda s: _results(s, "{not json")),
    case("experiment-out-corrupt-with-fresh", ("--out r.json", "cannot read"),
         lambda s: [*_results(s, '{"experiment": "pap'), "--fresh"]),
    case("experiment-out-not-utf8", ("--out r.json", "cannot read"), lambda s: _results(s, b"\xff\xfe{}")),
    case("experiment-out-not-results", ("--out r.json", "not a results file"),
         lambda s: [*_results(s, {"cells": [1, 2]}), "--fresh"]),
    case("experiment-out-other-format", ("--out r.json", "format 99", "--fresh"),
         lambda s: _results(s, {"experiment": "paper", "format": 99})),
    case("experiment-out-other-seeds", ("--seeds 10 (the default)", "--out r.json", "give --seeds 3"),
         lambda s: _results(s, {"experiment": "paper", "format": 1, "spec": {"seeds": 3}})),
    case("experiment-out-other-budget", ("leaving out --budget", "give --budget 800"),
         lambda s: _results(s, {"experiment": "paper", "format": 1, "spec": {"seeds": 10, "budget": 800}})),
    case("experiment-out-other-arms", ("--arms dqn", "--arms dqn,improved"),
         lambda s: [*_results(s, {"experiment": "paper", "format": 1, "spec": {"arms": ["dqn", "improved"]}}),
                    "--arms", "dqn"]),
    case("experiment-checkpoint-folder-is-a-file", ("--out r.json", "r.json.ckpt is a file"),
         lambda s: _beside_results(s, "r.json.ckpt", "x")),
    case("experiment-checkpoint-corrupt", ("--out r.json", "not a readable checkpoint", "ddqn.pt"),
         lambda s: _beside_results(s, "r.json.ckpt/ddqn.pt", b"PK\x03\x04junk")),
]


def _mkdir(s: Setup, name: str) -> Path:
    path = s.root / name
    path.mkdir(parents=True, exist_ok=True)
    return path


def snapshot(folder: Path) -> dict:
    """Every file and folder under ``folder`` (hidden ones too) with its bytes' hash and mtime."""
    state = {}
    for path in sorted(folder.rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_dir():
            state[key] = "folder"
        else:
            state[key] = (hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns)
    return state


def run_main(argv) -> int:
    """``main(argv)``, with argparse's exit turned into a return value."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


def _train_tiny(folder: Path) -> Path:
    """A finished tiny run of 1 000 env steps on the training harbour, seed 0."""
    config = _write(folder / "tiny.json", json.dumps(TINY))
    run = folder / "run"
    assert run_main([*TRAIN, "--steps", "1000", "--config", str(config), "--checkpoint-dir", str(run)]) == 0
    return run


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    return _train_tiny(tmp_path_factory.mktemp("trained"))


@pytest.fixture
def nothing_expensive(monkeypatch):
    """Exact planning and building a learner fail the test if they run."""
    from portdock.exact import values
    from portdock.learn.dqn import DQN

    def refuse(*args, **kwargs):
        raise AssertionError("expensive work started before the input was checked")

    monkeypatch.setattr(values, "q_value_iteration", refuse)
    monkeypatch.setattr(DQN, "__init__", refuse)
    monkeypatch.setattr(DQN, "load", refuse)


@pytest.mark.parametrize("bad", CASES, ids=[c.id for c in CASES])
def test_bad_input_is_one_line_exit_2_and_changes_nothing(bad, trained, tmp_path, monkeypatch, capsys,
                                                          nothing_expensive):
    monkeypatch.chdir(tmp_path)
    argv = bad.make(Setup(tmp_path, trained))
    before = snapshot(tmp_path)
    code = run_main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("portdock: error: "), err
    for fragment in bad.expect:
        assert fragment in lines[0], lines[0]
    assert "weights_only" not in err  # never the advice to load a checkpoint unsafely
    assert out == ""
    assert snapshot(tmp_path) == before


def test_a_read_only_checkpoint_folder_is_refused_before_training(tmp_path, monkeypatch, capsys, nothing_expensive):
    monkeypatch.chdir(tmp_path)
    if os.geteuid() == 0:  # root writes anywhere: fail the probe the way a read-only folder does
        import tempfile

        def read_only(*args, dir=None, **kwargs):
            if dir is not None and Path(dir).name == "locked":
                raise PermissionError(13, "Permission denied")
            return real(*args, dir=dir, **kwargs)

        real = tempfile.mkstemp
        monkeypatch.setattr(tempfile, "mkstemp", read_only)
    argv = _unwritable(Setup(tmp_path, None))
    before = snapshot(tmp_path)
    assert run_main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--checkpoint-dir" in err and "cannot write" in err
    assert snapshot(tmp_path) == before
    (tmp_path / "locked").chmod(0o700)


@pytest.mark.parametrize("fields, message", [
    ({"collision": float("nan")}, "collision must be a finite number"),
    ({"collision": float("-inf")}, "collision must be a finite number"),
    ({"goal": float("inf")}, "goal must be a finite number"),
    ({"step": "-0.1"}, "step must be a finite number"),
    ({"step": True}, "step must be a finite number"),
    ({"layer_penalty": -0.5}, "layer_penalty must be >= 0"),
])
def test_rewards_refuse_values_value_iteration_cannot_solve(fields, message):
    from portdock import Rewards

    with pytest.raises(ValueError, match=message):
        Rewards(**fields)
    assert Rewards(collision=-50).collision == -50.0 and isinstance(Rewards(goal=3).goal, float)


def test_the_real_command_prints_one_line_and_no_traceback(tmp_path):
    """The same through ``python -m portdock`` itself (its own process, its exit status)."""
    for argv, message in ([["plan", "--seed", "-1"], "argument --seed"],
                          [["plan", "--map", str(_write(tmp_path / "m.txt", "S.G\n..\xe9".encode("latin-1")))],
                           "not UTF-8 text"]):
        proc = subprocess.run([sys.executable, "-m", "portdock", *argv], capture_output=True, text=True,
                              cwd=tmp_path, env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=120)
        assert proc.returncode == 2 and proc.stdout == ""
        assert len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr
    help_ = subprocess.run([sys.executable, "-m", "portdock", "train", "--help"], capture_output=True, text=True,
                           env={**os.environ, "OMP_NUM_THREADS": "1"}, timeout=120)
    assert help_.returncode == 0 and "--checkpoint-dir" in help_.stdout and "thread" in help_.stdout


def test_a_byte_order_mark_is_not_an_error(tmp_path):
    from portdock import PortMap

    path = _write(tmp_path / "port.txt", "\ufeffS.G\n...\n".encode())
    assert PortMap.from_ascii_file(path).shape == (2, 3)
    assert PortMap.from_ascii("\ufeffS.G").goal == (0, 2)


def test_the_snake_puts_the_berth_that_far(tmp_path):
    from portdock import PortMap

    pm = PortMap.from_ascii(serpentine(450))
    assert pm.water_distance()[pm.starts[0]] == 450


# -- size limits and progress --------------------------------------------------------------
def test_exact_planning_cost_follows_the_grid():
    from portdock import PortMap, exact

    small = exact.exact_planning_cost((100, 100))
    large = exact.exact_planning_cost((200, 200))
    assert small.cells == 10_000 and large.cells == 40_000
    assert large.bytes == 4 * small.bytes
    assert large.sweeps == 400 + 100 and small.sweeps == 200 + 100  # rows + cols + 100
    corridor = PortMap.from_ascii("S" + "." * 98 + "G")
    assert exact.exact_planning_cost(corridor).sweeps == 99 + 100  # the route's length, not the grid's
    assert exact.exact_planning_cost(corridor).seconds == pytest.approx(
        exact.SWEEP_SECONDS_PER_STATE * 100 * 199)


def test_the_estimated_sweeps_bound_the_real_ones():
    """Value iteration converges within the estimated number of sweeps (so the estimate
    of its time is not optimistic), on open water and behind a breakwater, in calm and wind."""
    from portdock import PortDockingEnv, PortMap, exact

    land = np.zeros((30, 30), bool)
    land[10, :20] = True
    land[20, 10:] = True
    pm = PortMap.from_array(land, [(29, 0)], (0, 29))
    estimate = exact.exact_planning_cost(pm).sweeps
    for wind in ("none", "high"):
        env = PortDockingEnv(pm, wind=wind, expansion_depth=1)
        exact.q_value_iteration(env, 1.0, max_iter=estimate)  # raises if it needs more
        with pytest.raises(RuntimeError, match="did not converge"):
            exact.q_value_iteration(env, 1.0, max_iter=estimate // 4)


def test_a_long_value_iteration_shows_a_progress_bar(monkeypatch, capsys):
    from portdock import PortDockingEnv, world, exact

    env = PortDockingEnv(world.training_harbour(), wind="medium")
    from portdock.exact import cost

    monkeypatch.setattr(cost, "PROGRESS_DELAY", 0.0)  # as if each solve took long
    with exact.progress_bars(True):  # as the command line asks, unless --no-progress
        want = exact.q_value_iteration(env, 0.99)
    assert "value iteration (12 x 18 grid)" in capsys.readouterr().err
    quiet = exact.q_value_iteration(env, 0.99)  # by default only a terminal gets bars (not a notebook)
    assert capsys.readouterr().err == ""
    with exact.progress_bars(False):
        got = exact.q_value_iteration(env, 0.99)
    assert capsys.readouterr().err == ""
    np.testing.assert_array_equal(got, want)  # the same arithmetic, with or without a bar
    np.testing.assert_array_equal(quiet, want)


def test_a_large_grid_is_allowed_when_the_limit_is_raised(tmp_path, monkeypatch, capsys, nothing_expensive):
    """--max-cells moves the limit: the same map passes the size check and reaches planning."""
    monkeypatch.chdir(tmp_path)
    big = _write(tmp_path / "big.txt", "S" + "." * 59 + "\n" + ("." * 60 + "\n") * 58 + "." * 59 + "G")
    assert run_main(["plan", "--map", str(big), "--max-cells", "3000", "--no-progress"]) == 2
    assert "--max-cells" in capsys.readouterr().err
    assert run_main(["plan", "--map", str(big), "--max-cells", "4000", "--no-progress"]) == 1  # planning starts
    assert "expensive work started" in capsys.readouterr().err


# -- Ctrl-C and killed saves ------------------------------------------------------------------
def _cli(*argv, **kwargs):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "portdock", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, **kwargs)


def _wait_for(path: Path, proc, seconds: float = 120) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


def test_ctrl_c_saves_the_run_and_says_how_to_resume(tmp_path):
    config = _write(tmp_path / "tiny.json", json.dumps(TINY))
    run = tmp_path / "run"
    proc = _cli("train", "--map", "training", "--no-progress", "--steps", "5000000", "--config", str(config),
                "--checkpoint-dir", str(run), "--checkpoint-every", "1000", "--json", str(tmp_path / "summary.json"),
                cwd=tmp_path)
    _wait_for(run / "agent.pt", proc)  # training is under way: its first checkpoint is written
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("portdock: interrupted at ") and "resume with: python -m portdock train" in last
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "interrupted" and 1000 <= record["env_steps"] < 5_000_000
    assert json.loads((tmp_path / "summary.json").read_text()) == record
    assert "--resume" in record["resume"] and str(run) in record["resume"]
    from portdock import PortDockingEnv, world
    from portdock.learn.dqn import DQN

    agent = DQN.load(run / "agent.pt", PortDockingEnv(world.training_harbour(), wind="medium"))
    assert agent.step == record["env_steps"]  # saved where it stopped, not at an earlier checkpoint
    # the printed command continues it (here with a nearer budget)
    assert run_main(["train", "--map", "training", "--no-progress", "--config", str(config), "--checkpoint-dir",
                     str(run), "--resume", "--steps", str(agent.step + 64)]) == 0
    assert json.loads((run / "run.json").read_text())["status"] == "finished"


def test_ctrl_c_saves_a_population_and_resume_continues_it(tmp_path, capsys):
    """``--learner improved`` (a PBT population) stops on Ctrl-C and saves; ``--resume`` continues the
    population (its lineage and generators), and a flag that contradicts the checkpoint is refused."""
    config = _write(tmp_path / "tiny.json", json.dumps(TINY))
    run = tmp_path / "run"
    proc = _cli("train", "--map", "training", "--learner", "improved", "--no-progress", "--steps", "5000000",
                "--config", str(config), "--checkpoint-dir", str(run), "--checkpoint-every", "200", cwd=tmp_path)
    _wait_for(run / "agent.pt", proc)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "interrupted" and "--learner improved" in record["resume"]
    assert f"resume with: {record['resume']}" in err
    from portdock import PortDockingEnv, world
    from portdock.learn.pbt import PBT

    env = PortDockingEnv(world.training_harbour(), wind="medium")
    saved = PBT.load(run / "agent.pt", env)
    assert saved.step == record["env_steps"] and saved.members == 10
    assert record["seeds"] == saved.seeds
    base = ["train", "--map", "training", "--no-progress", "--config", str(config), "--checkpoint-dir", str(run),
            "--resume", "--steps", str(saved.step + 64)]
    assert run_main([*base, "--learner", "dqn"]) == 2
    assert "--learner dqn contradicts the checkpoint" in capsys.readouterr().err
    assert run_main([*base, "--seed", "3"]) == 2
    assert "--seed 3 contradicts the checkpoint, trained with seed 0" in capsys.readouterr().err
    assert run_main([*base, "--learner", "improved"]) == 0
    resumed = PBT.load(run / "agent.pt", env)
    assert resumed.step == saved.step + 64 and resumed.lr_history["updates"][:len(saved.lr_history["updates"])] \
        == saved.lr_history["updates"]
    assert json.loads((run / "run.json").read_text())["status"] == "finished"


def _wait_for_text(proc, text: str, seconds: float = 120) -> str:
    """Read ``proc``'s stderr until ``text`` shows up; returns what was read."""
    import threading

    seen, found = [], threading.Event()

    def read():
        while True:
            chunk = os.read(proc.stderr.fileno(), 4096)
            if not chunk:
                break
            seen.append(chunk.decode(errors="replace"))
            if text in "".join(seen):
                found.set()
                break

    threading.Thread(target=read, daemon=True).start()
    assert found.wait(seconds), "".join(seen)
    return "".join(seen)


def test_ctrl_c_during_plan_saves_beside_the_summary(tmp_path):
    proc = _cli("plan", "--map", "training", "--steps", "5000000", "--json", str(tmp_path / "route.json"),
                cwd=tmp_path)
    _wait_for_text(proc, "DQN:")  # the training progress bar: training is under way
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert not (tmp_path / "route.json").exists()  # no route from a half-trained policy
    record = json.loads((tmp_path / "portdock-run" / "run.json").read_text())
    assert record["status"] == "interrupted" and (tmp_path / "portdock-run" / "agent.pt").is_file()
    assert "--checkpoint-dir" in record["resume"] and "plan" in record["resume"]
    assert f"resume with: {record['resume']}" in err


def test_temporaries_of_a_killed_save_are_removed_on_the_next_start(tmp_path, trained, capsys):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = [run / f".agent.pt.{int(dead.stdout)}.k2j4h5.tmp", run / ".agent.pt.x7y8z9w0.tmp"]
    for path in stale:
        path.write_bytes(b"half a checkpoint")
    keep = run / "notes.tmp"
    keep.write_text("mine")
    config = _write(tmp_path / "tiny.json", json.dumps(TINY))
    assert run_main(["train", "--map", "training", "--no-progress", "--config", str(config), "--checkpoint-dir",
                     str(run), "--resume", "--steps", "1100"]) == 0
    err = capsys.readouterr().err
    assert err.count("left in") == 2 and "interrupted" in err
    assert not any(p.exists() for p in stale) and keep.read_text() == "mine"


def test_the_checkpoint_keys_are_those_dqn_writes(trained):
    import torch

    from portdock.cli import DQN_CHECKPOINT_KEYS

    assert set(torch.load(trained / "agent.pt", weights_only=True)) == set(DQN_CHECKPOINT_KEYS)


# -- the timing table -------------------------------------------------------------------------
def _time_cases(only: str | None = None) -> None:  # pragma: no cover - a script, not a test
    """Run each case (each whose id holds ``only``) as its own ``python -m portdock`` and
    print the seconds to its error.

    Wall-clock seconds, and the CPU seconds of the process (which a busy machine inflates
    less); the two baselines are what starting Python with portdock, and with torch, cost.
    """
    import resource
    import tempfile

    def cpu() -> float:
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    for what, code in (("python -c 'import portdock'", "import portdock"),
                       ("python -c 'import portdock.learn.dqn' (loads torch)", "import portdock.learn.dqn")):
        t0, c0 = time.perf_counter(), cpu()
        subprocess.run([sys.executable, "-c", code], env=env, check=True)
        print(f"{'baseline: ' + what:52s} {time.perf_counter() - t0:5.2f} s  cpu {cpu() - c0:5.2f} s", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        trained_run = _train_tiny(Path(tmp) / "trained")
        rows = []
        for bad in [c for c in CASES if only is None or only in c.id]:
            folder = Path(tmp) / bad.id
            folder.mkdir()
            argv = bad.make(Setup(folder, trained_run))
            t0, c0 = time.perf_counter(), cpu()
            proc = subprocess.run([sys.executable, "-m", "portdock", *argv], cwd=folder, capture_output=True,
                                  text=True, env=env, timeout=60)
            seconds, cpu_seconds = time.perf_counter() - t0, cpu() - c0
            lines = proc.stderr.strip().splitlines()
            ok = proc.returncode == 2 and len(lines) == 1 and "Traceback" not in proc.stderr
            rows.append((bad.id, proc.returncode, len(lines), seconds, ok, cpu_seconds))
            print(f"{bad.id:36s} exit {proc.returncode}  {len(lines)} line  {seconds:5.2f} s  cpu {cpu_seconds:5.2f} s  "
                  f"{'ok' if ok else 'FAIL'}", flush=True)
        times = [r[3] for r in rows]
        cpus = [r[5] for r in rows]
        print(f"\n{len(rows)} cases: {sum(r[4] for r in rows)} ok; seconds to the error: median "
              f"{np.median(times):.2f}, max {max(times):.2f} ({rows[int(np.argmax(times))][0]}); "
              f"{sum(t > 5 for t in times)} over 5 s; CPU seconds: median {np.median(cpus):.2f}, "
              f"max {max(cpus):.2f}")


if __name__ == "__main__":  # pragma: no cover
    _time_cases(sys.argv[1] if len(sys.argv) > 1 else None)
