"""``python -m portdock``: the JSON summary has its documented fields; bad input exits nonzero."""

import json

import pytest

from portdock.cli import main

FIELDS = {"grid_path", "turning_points", "route", "success", "collision_free", "min_clearance",
          "policy_return", "optimal_return", "env_steps", "seconds"}


def test_plan_writes_the_documented_json_and_a_figure(tmp_path):
    out, summary = tmp_path / "route.png", tmp_path / "route.json"
    code = main(["plan", "--map", "training", "--wind", "low", "--steps", "20000", "--seed", "0",
                 "--no-progress", "--json", str(summary), "--out", str(out)])
    data = json.loads(summary.read_text())
    assert FIELDS <= set(data)
    assert out.stat().st_size > 1000
    assert data["env_steps"] >= 20000
    path = data["grid_path"]
    assert all(abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1 for a, b in zip(path, path[1:]))
    # seed 0 docks on the training harbour within 20 000 steps (a known outcome of this run)
    assert data["success"] and code == 0
    assert path[-1] == data["goal"] and path[0] == data["start"]
    assert data["collision_free"] and data["min_clearance"] >= 0.5 - 1e-9
    assert data["route"][0] == pytest.approx(path[0]) and data["route"][-1] == pytest.approx(path[-1])
    assert data["policy_return"] <= data["optimal_return"] + 1e-9


def test_plan_refuses_a_figure_name_it_cannot_write_before_training(tmp_path, capsys, monkeypatch):
    from portdock.dqn import DQN

    def no_training(*args, **kwargs):
        raise AssertionError("trained before the --out name was checked")

    monkeypatch.setattr(DQN, "__init__", no_training)
    assert main(["plan", "--map", "training", "--steps", "100000", "--out", str(tmp_path / "route"),
                 "--json", str(tmp_path / "route.json")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and ".png" in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # neither the figure nor the summary was written


def test_config_file_with_wrong_values_is_one_clear_error(tmp_path, capsys):
    for fields, message in [({"batch_size": "32"}, "batch_size must be an integer"),
                            ({"hidden": 5}, "hidden must be a tuple"),
                            ({"max_grad_norm": -1}, "max_grad_norm must be positive"),
                            ([1, 2], "one JSON object")]:
        config = tmp_path / "config.json"
        config.write_text(json.dumps(fields))
        code = main(["train", "--map", "training", "--steps", "100", "--no-progress", "--config", str(config),
                     "--checkpoint-dir", str(tmp_path / "run")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and message in err and len(err.splitlines()) == 1


def test_an_empty_checkpoint_file_is_a_clear_error(tmp_path, capsys):
    (tmp_path / "agent.pt").write_bytes(b"")
    assert main(["train", "--map", "training", "--checkpoint-dir", str(tmp_path), "--resume"]) == 2
    assert "not a readable checkpoint" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["plan", "--map", "no_such_map.txt"], "no map file"),
    (["plan", "--wind", "gale", "--steps", "10"], "unknown wind level"),
    (["plan", "--map", "training", "--start", "0,0", "--steps", "10"], "on land"),
])
def test_bad_input_exits_with_status_2_and_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_bad_flags_exit_nonzero():
    for argv in (["plan", "--start", "not-a-cell"], ["plan", "--steps", "0"],
                 ["train", "--checkpoint-dir", "x", "--checkpoint-every", "-5"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2


def test_train_refuses_to_overwrite_and_resumes(tmp_path, capsys):
    args = ["train", "--map", "training", "--steps", "2000", "--no-progress", "--checkpoint-dir", str(tmp_path)]
    assert main(args) == 0
    assert (tmp_path / "agent.pt").exists()
    assert main(args) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert main(args[:4] + ["4000"] + args[5:] + ["--resume"]) == 0
    assert "trained to 4000" in capsys.readouterr().out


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


def test_the_preset_follows_the_size_of_the_port():
    from portdock.cli import _config, _task, build_parser
    from portdock.dqn import book_config, large_port_config

    def config(*argv):
        args = build_parser().parse_args(["plan", *argv])
        return _config(args, _task(args))

    assert config("--map", "training").hidden == book_config().hidden
    big = config("--map", "bundled")
    assert (big.hidden, big.batch_size, big.updates_per_iteration) == (
        large_port_config().hidden, large_port_config().batch_size, large_port_config().updates_per_iteration)
    assert config("--map", "bundled", "--preset", "small").hidden == book_config().hidden
    assert config("--map", "training", "--preset", "large", "--steps", "500").total_steps == 500
