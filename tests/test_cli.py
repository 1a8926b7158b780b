"""``python -m portdock``: the JSON summary has its documented fields, runs resume, warnings
name their cause, threads are chosen deliberately. Bad input: ``tests/test_bad_input.py``."""

import json
import os
import subprocess
import sys

import pytest

from portdock.cli import main

FIELDS = {"grid_path", "turning_points", "route", "success", "collision_free", "min_clearance",
          "policy_return", "optimal_return", "env_steps", "seconds", "max_episode_steps"}


#: A basin with a pier: the route to the berth turns around it. Trained until it counts as
#: near-optimal (the command's default), every one of seeds 0-3 plans the exact optimum, so
#: the outcome does not hang on one training trajectory, which rounding differences
#: between machines could change.
PIER = """
S.........
..######..
..........
.........G
"""


def test_plan_writes_the_documented_json_and_a_figure(tmp_path):
    port = tmp_path / "pier.txt"
    port.write_text(PIER)
    out, summary = tmp_path / "route.png", tmp_path / "route.json"
    code = main(["plan", "--map", str(port), "--wind", "low", "--expansion", "1", "--seed", "0",
                 "--no-progress", "--json", str(summary), "--out", str(out)])
    data = json.loads(summary.read_text())
    assert FIELDS <= set(data)
    assert out.stat().st_size > 1000
    assert data["env_steps"] >= 3 * 1_000  # three evaluations in a row, at least
    path = data["grid_path"]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(path, path[1:]))
    assert data["success"] and code == 0
    assert data["policy_return"] == pytest.approx(data["optimal_return"], abs=1e-9)  # the optimum
    assert path[0] == data["start"] == [0, 0] and path[-1] == data["goal"] == [3, 9]
    assert len(data["turning_points"]) >= 3  # around the pier
    assert data["collision_free"] and data["min_clearance"] >= 0.5 - 1e-9
    assert data["route"][0] == pytest.approx(path[0]) and data["route"][-1] == pytest.approx(path[-1])
    assert data["max_episode_steps"] == 400
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pier.txt", "route.json", "route.png"]  # no temporary


def test_a_run_stopped_once_near_optimal_plans_with_the_policy_that_counted(tmp_path):
    """Training stops right after the evaluation that made it count, not one update later
    (an update after it once changed seed 2's greedy policy into one that never docks)."""
    port = tmp_path / "pier.txt"
    port.write_text(PIER)
    for seed in range(1, 4):
        summary = tmp_path / f"route{seed}.json"
        assert main(["plan", "--map", str(port), "--wind", "low", "--expansion", "1", "--seed", str(seed),
                     "--no-progress", "--json", str(summary), "--out", str(tmp_path / "r.png")]) == 0
        data = json.loads(summary.read_text())
        assert data["success"] and data["policy_return"] == pytest.approx(data["optimal_return"], abs=1e-9), seed


def test_plan_refuses_a_figure_name_it_cannot_write_before_training(tmp_path, capsys, monkeypatch):
    from portdock.learn.dqn import DQN

    def no_training(*args, **kwargs):
        raise AssertionError("trained before the --out name was checked")

    monkeypatch.setattr(DQN, "__init__", no_training)
    assert main(["plan", "--map", "training", "--steps", "100000", "--out", str(tmp_path / "route"),
                 "--json", str(tmp_path / "route.json")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and ".png" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # neither the figure nor the summary was written


def test_train_refuses_to_overwrite_and_resumes(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["train", "--map", "training", "--steps", "2000", "--no-progress", "--checkpoint-dir", str(run)]
    assert main(args) == 0
    assert (run / "agent.pt").exists()
    record = json.loads((run / "run.json").read_text())
    assert record["status"] == "finished" and record["env_steps"] == 2000 and record["seeds"] == [0]
    assert main(args) == 2
    assert "pass --resume" in capsys.readouterr().err
    # --seed 0 is the checkpoint's own seed: no contradiction
    assert main(args[:4] + ["4000"] + args[5:] + ["--resume", "--seed", "0", "--json", str(tmp_path / "s.json")]) == 0
    assert "trained to 4000" in capsys.readouterr().out
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["env_steps"] == 4000 and summary["status"] == "finished"
    assert summary == json.loads((run / "run.json").read_text())


def test_plan_warns_when_even_the_optimum_does_not_dock(tmp_path, capsys):
    # high wind blowing north on the marina, expansion depth 4: with the default collision
    # reward (-10) the exact optimum steers into land (as chapter 8 shows for wind blowing
    # east); -50 makes it dock again
    argv = ["plan", "--wind", "high", "--wind-direction", "N", "--steps", "600", "--no-progress"]
    main(argv + ["--json", str(tmp_path / "a.json")])
    err = capsys.readouterr().err
    assert "even the optimal policy docks" in err and "with --collision -50 the optimum docks" in err
    assert json.loads((tmp_path / "a.json").read_text())["optimal_success_probability"] < 0.5
    main(argv + ["--collision", "-50", "--json", str(tmp_path / "b.json")])
    assert "warning" not in capsys.readouterr().err
    assert json.loads((tmp_path / "b.json").read_text())["optimal_success_probability"] >= 0.99
    assert main(argv + ["--collision", "5"]) == 2


def test_the_warning_names_the_episode_limit_when_it_is_the_cause(capsys):
    """A serpentine channel 30 steps long under high wind: within 32 steps even the optimum
    docks with probability 0.28 (drift costs steps); four times the limit helps, and the
    warning says so and names the flag."""
    from conftest import serpentine

    from portdock import PortDockingEnv, PortMap, exact
    from portdock.cli import warn_if_the_optimum_does_not_dock as _warn_if_the_optimum_does_not_dock
    from portdock.exact.evaluation import Scorer

    env = PortDockingEnv(PortMap.from_ascii(serpentine(30, width=8)), wind="high", wind_direction="E",
                         expansion_depth=0)
    scorer = Scorer(env, horizon=32)
    worst = _warn_if_the_optimum_does_not_dock(env, scorer, 32)
    err = capsys.readouterr().err
    assert worst == pytest.approx(exact.policy_statistics(env, scorer.optimal_policy, horizon=32).success.min())
    assert worst < 0.5
    assert "32-step episode limit" in err and "--max-episode-steps 128" in err


def test_max_episode_steps_sets_the_limit_of_scoring(tmp_path):
    summary = tmp_path / "route.json"
    main(["plan", "--map", "training", "--steps", "300", "--no-progress", "--max-episode-steps", "50",
          "--json", str(summary)])
    assert json.loads(summary.read_text())["max_episode_steps"] == 50


def test_the_default_is_the_reward_alone_and_a_preset_follows_the_size_of_the_port():
    from portdock.cli import build_parser, config_from_args as _config, load_map as _load_map
    from portdock.learn import improved
    from portdock.learn.config import help_of
    from portdock.learn.presets import book_config, large_port_config

    def config(*argv):
        args = build_parser().parse_args(["plan", *argv])
        return _config(args, _load_map(args))

    default = config("--map", "bundled")
    assert default == improved.learner_config("ddqn_per", _load_map(build_parser().parse_args(["plan"])))
    assert (default.network, help_of(default), default.exploring_starts) == ("table", "none", False)
    assert help_of(config("--map", "training", "--potential", "chart_q")) == "chart_q"
    assert help_of(config("--map", "training", "--learner", "improved", "--potential", "distance")) == "distance"
    assert config("--map", "training", "--preset", "auto").hidden == book_config().hidden
    big = config("--map", "bundled", "--preset", "auto")
    assert (big.hidden, big.batch_size, big.updates_per_iteration) == (
        large_port_config().hidden, large_port_config().batch_size, large_port_config().updates_per_iteration)
    assert help_of(big) == "chart"  # the chapters' presets are shaped by the chart: a labelled help
    assert config("--map", "bundled", "--preset", "small").hidden == book_config().hidden
    assert config("--map", "training", "--preset", "large", "--steps", "500").total_steps == 500
    assert config("--map", "training", "--max-episode-steps", "800").max_episode_steps == 800


def test_plan_says_which_help_and_which_discount_it_used(tmp_path, capsys):
    """Generated port 10004 under medium wind: the optimum of gamma = 0.99 loiters (score 0.39),
    that of 0.995 docks; plan picks 0.995 and says so, and names the help, on stderr and in the JSON."""
    from portdock import world

    port = tmp_path / "p.txt"
    port.write_text(world.generate(10004, 20, 28).to_ascii())
    summary = tmp_path / "s.json"
    main(["plan", "--map", str(port), "--wind", "medium", "--collision", "-50", "--steps", "2000", "--no-progress",
          "--json", str(summary)])
    err = capsys.readouterr().err
    assert "help: no help: the environment's reward alone" in err and "discount gamma = 0.995" in err
    data = json.loads(summary.read_text())
    assert (data["help"], data["gamma"]) == ("none", 0.995)
    main(["plan", "--map", "training", "--potential", "distance", "--steps", "2000", "--no-progress",
          "--json", str(summary)])
    err = capsys.readouterr().err
    assert "help: help from the map's geometry" in err and "discount" not in err
    assert (json.loads(summary.read_text())["help"], json.loads(summary.read_text())["gamma"]) == ("distance", 0.99)


def test_learner_memory_counts_the_replay_and_its_tree():
    from portdock.cli import learner_bytes
    from portdock.learn.presets import book_config

    uniform = book_config(buffer_size=1024, prioritized=False, n_envs=1)
    prioritized = book_config(buffer_size=1024, n_envs=1)
    # 29 bytes per stored transition (two int64 states, an int64 action, a float32 reward,
    # a bool), twice over (the checkpoint's copy); the sum tree has 2 * 1024 float64 nodes
    assert learner_bytes(uniform, 1, 0) == 2 * 29 * 1024 + 200
    assert learner_bytes(prioritized, 1, 0) - learner_bytes(uniform, 1, 0) == 2 * 16 * 1024
    assert learner_bytes(prioritized, 3, 0) == 3 * learner_bytes(prioritized, 1, 0)


# -- threads ---------------------------------------------------------------------------
def test_threads_flag_in_the_help():
    from portdock.cli import build_parser

    text = " ".join(build_parser().format_help().split())
    assert "ONE thread unless --threads N" in text and "PORTDOCK_THREADS" in text


def test_a_resumed_run_keeps_its_own_episode_limit(tmp_path):
    """A berth 450 steps away needs --max-episode-steps; resuming without the flag uses the
    checkpoint's limit (the flag need not be repeated, and is not refused)."""
    from conftest import serpentine

    port = tmp_path / "snake.txt"
    port.write_text(serpentine(450))
    config = tmp_path / "tiny.json"
    config.write_text(json.dumps({"network": "mlp", "hidden": [8], "n_envs": 4, "batch_size": 16, "learning_starts": 64,
                                  "eval_every": 500, "buffer_size": 1000}))
    run = ["train", "--map", str(port), "--no-progress", "--checkpoint-dir", str(tmp_path / "run")]
    assert main([*run, "--steps", "500"]) == 2  # 450 steps away, beyond the default 400
    assert main([*run, "--steps", "500", "--config", str(config), "--max-episode-steps", "1024"]) == 0
    assert main([*run, "--steps", "600", "--resume"]) == 0
    assert json.loads((tmp_path / "run" / "run.json").read_text())["env_steps"] == 600


def test_learner_improved_trains_a_population_and_plans_with_its_best_member(tmp_path):
    out = tmp_path / "plan.json"
    code = main(["plan", "--map", "training", "--learner", "improved", "--steps", "2000", "--no-progress",
                 "--json", str(out)])
    summary = json.loads(out.read_text())
    assert code in (0, 1) and summary["learner"] == "improved" and summary["members"] == 10
    assert 0 <= summary["member"] < 10 and summary["env_steps"] == 2000


def test_learner_flags_are_checked_before_training(tmp_path, capsys):
    assert main(["plan", "--map", "training", "--learner", "dqn", "--preset", "small", "--steps", "10"]) == 2
    assert "--preset applies to the default learner only" in capsys.readouterr().err
    assert main(["experiment", "paper", "--arms", "ppo", "--out", str(tmp_path / "r.json")]) == 2
    assert "unknown learner 'ppo'" in capsys.readouterr().err


def test_without_steps_training_stops_once_near_optimal_within_the_ports_budget(tmp_path, capsys):
    from portdock import world
    from portdock.learn.improved import default_budget

    out = tmp_path / "plan.json"
    main(["plan", "--map", "training", "--learner", "ddqn_per", "--wind", "low", "--no-progress",
          "--json", str(out)])
    summary = json.loads(out.read_text())
    assert "training until near-optimal" in capsys.readouterr().err
    assert summary["env_steps"] <= default_budget(world.training_harbour())
    assert summary["near_optimal"] == (summary["env_steps"] < default_budget(world.training_harbour()))
