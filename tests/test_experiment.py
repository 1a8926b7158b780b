"""portdock.experiment: the convergence experiment is resumable and refuses foreign results."""

import json

import pytest

from portdock import experiment, results
from portdock.cli import main
from portdock.provenance import source_hash

TINY = experiment.ExperimentSpec(seeds=2, populations=1, members=2, budget=800, port="training",
                                 arms=("dqn", "improved"))


def _strip(results):
    return {name: [{k: v for k, v in h.items() if k != "eval/seconds"} for h in u["histories"]]
            for name, u in results["units"].items()}


def _small(monkeypatch):
    # the tiny spec's learners: a small network and an evaluation every 400 steps
    real = experiment.ExperimentSpec.config
    monkeypatch.setattr(experiment.ExperimentSpec, "config",
                        lambda self, arm, pm: real(self, arm, pm).__class__(
                            **{**real(self, arm, pm).__dict__, "n_envs": 4, "eval_every": 400,
                               "learning_starts": 200, "buffer_size": 1_000}))
    monkeypatch.setattr(experiment.ExperimentSpec, "pbt",
                        lambda self, p: experiment.improved.improved_pbt(p, members=self.members, interval=50,
                                                                                  ranking=self.ranking))


def test_the_experiment_writes_its_results_with_provenance_and_resumes(tmp_path, monkeypatch):
    _small(monkeypatch)
    out = tmp_path / "r.json"
    full = experiment.run_experiment(TINY, out, progress=False, argv=["python -m portdock", "experiment", "x"])
    data = json.loads(out.read_text())
    assert data["complete"] and set(data["units"]) == {"dqn", "improved/pop0"}
    assert data["provenance"]["source_hash"] == source_hash() and data["provenance"]["command"].endswith("experiment x")
    assert len(data["units"]["dqn"]["histories"]) == 2 and "return_curve" in data["units"]["dqn"]["histories"][0]
    # an interrupted run: the file lost its last unit; running again redoes only that one, identically
    del data["units"]["improved/pop0"]
    data["complete"] = False
    out.write_text(json.dumps(data))
    with pytest.raises(results.ResultsError, match="unfinished"):
        results.load_results(out)
    resumed = experiment.run_experiment(TINY, out, progress=False)
    assert _strip(resumed) == _strip(full)
    assert results.load_results(out)["complete"]
    summary = results.summarize(resumed)
    assert set(summary) == {"dqn", "improved"} and summary["dqn"]["runs"] == 2
    assert "population_best_steps" in summary["improved"]


def test_results_of_another_task_or_of_other_code_are_refused(tmp_path, monkeypatch):
    _small(monkeypatch)
    out = tmp_path / "r.json"
    experiment.run_experiment(TINY, out, progress=False)
    other = experiment.ExperimentSpec(**{**TINY.__dict__, "wind_seed": 3})
    with pytest.raises(results.ResultsError, match="another spec|another task"):
        experiment.run_experiment(other, out, progress=False)
    data = json.loads(out.read_text())
    data["provenance"]["source_hash"] = "0" * 16
    out.write_text(json.dumps(data))
    with pytest.raises(results.ResultsError, match="other learning code"):
        results.load_results(out)
    out.write_text("{not json")
    with pytest.raises(results.ResultsError, match="cannot read"):
        results.load_results(out)
    with pytest.raises(results.ResultsError, match="no results file"):
        results.load_results(tmp_path / "absent.json")


def test_bad_experiment_arguments_are_one_line(capsys, tmp_path):
    assert main(["experiment", "paper", "--arms", "dqn,ppo", "--out", str(tmp_path / "x.json")]) == 2
    assert "unknown learner 'ppo'" in capsys.readouterr().err
    assert main(["experiment", "paper", "--seeds", "0", "--out", str(tmp_path / "x.json")]) == 2
    assert "seeds must be a positive" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_a_killed_experiment_rerun_gives_the_uninterrupted_histories(tmp_path, monkeypatch):
    """SIGKILL once a unit has checkpointed, then the same run again: the histories equal,
    to the bit, those of a run that was never interrupted."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    _small(monkeypatch)
    want = experiment.run_experiment(TINY, tmp_path / "whole.json", checkpoint_every=200, progress=False)
    out = tmp_path / "r.json"
    script = ("import sys; sys.path.insert(0, sys.argv[1]); import pytest, test_experiment as t; "
              "t._small(pytest.MonkeyPatch()); "
              "t.experiment.run_experiment(t.TINY, sys.argv[2], checkpoint_every=200, progress=False)")
    proc = subprocess.Popen([sys.executable, "-c", script, str(Path(__file__).parent), str(out)],
                            env={**os.environ, "OMP_NUM_THREADS": "1"}, stderr=subprocess.PIPE, text=True)
    ckpt = out.with_name(out.name + ".ckpt")
    deadline = time.monotonic() + 300
    while not any(ckpt.glob("*.pt")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no unit ever checkpointed"
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert not (out.is_file() and json.loads(out.read_text())["complete"])  # killed before the end
    got = experiment.run_experiment(TINY, out, checkpoint_every=200, progress=False)
    assert got["complete"] and _strip(got) == _strip(want)
    assert not ckpt.exists()  # the finished run's checkpoints are gone


# -- the command's checks (portdock.cli.experiment_args) ------------------------------------
def test_the_commands_torch_free_copies_match_the_package():
    """The names, defaults and replay sizes the command checks without torch are the package's own."""
    import dataclasses

    from portdock.cli import args as ea
    from portdock.cli import experiment_args
    from portdock.cli.task import learner_bytes
    from portdock.learn.presets import book_config
    from portdock.world.ports import bundled, training_harbour

    assert ea.EXPERIMENT_ARMS == tuple(experiment.improved.LEARNERS)
    assert set(ea.BASELINE_ARMS) == set(ea.EXPERIMENT_ARMS) - {"improved"}
    assert ea.DEFAULT_RESULTS == results.DEFAULT_OUT and experiment_args.RESULTS_FORMAT == results.FORMAT
    defaults = {f.name: f.default for f in dataclasses.fields(experiment.ExperimentSpec)}
    assert ea.DEFAULT_COUNTS == {k: defaults[k] for k in ("seeds", "populations", "members")}
    for pm in (bundled(), training_harbour()):
        for arm in ea.EXPERIMENT_ARMS:
            for spec in (experiment.ExperimentSpec(), experiment.ExperimentSpec(budget=800, potential="none",
                                                                                epsilon="paper")):
                cfg = spec.config(arm, pm)
                assert (cfg.buffer_size, cfg.prioritized) == experiment_args.ARM_REPLAY[arm]
                assert (cfg.network, cfg.hidden) == ("table", ())  # as the command's estimate assumes
                estimate = book_config(buffer_size=cfg.buffer_size, prioritized=cfg.prioritized, network="table",
                                       hidden=())
                assert learner_bytes(estimate, 7, pm.land.size) == learner_bytes(cfg, 7, pm.land.size)


def test_the_recorded_commands_still_parse_to_their_results_spec(tmp_path):
    """Every results file's own command passes the checks and gives the spec the file holds,
    so that running it again resumes (here with --out moved to a new file)."""
    import dataclasses
    import shlex
    from pathlib import Path

    from portdock.cli.experiment_args import experiment_args

    found = 0
    for path in sorted((Path(__file__).resolve().parents[1] / "results").glob("*.json")):
        data = json.loads(path.read_text())
        if data.get("experiment") != "paper":
            continue
        argv = shlex.split(data["provenance"]["command"])
        argv = argv[argv.index("experiment") + 1:] if "experiment" in argv else argv[2:]
        if "--out" in argv:
            argv[argv.index("--out") + 1] = str(tmp_path / path.name)
        else:
            argv += ["--out", str(tmp_path / path.name)]
        args = experiment_args(argv)
        spec = experiment.ExperimentSpec(seeds=args.seeds, populations=args.populations, members=args.members,
                                         budget=args.budget, arms=args.arms, potential=args.potential,
                                         epsilon=args.epsilon, ranking=args.ranking, rates=args.rates)
        assert json.loads(json.dumps(dataclasses.asdict(spec))) == data["spec"], path.name
        found += 1
    assert found >= 4


def test_every_results_file_holds_the_settings_its_spec_gives_today():
    """The learners' configs, help and PBT settings a results file recorded are what the
    experiment's code (``ExperimentSpec.config``, the presets, ``TUNED_ALPHA``) gives for its
    spec now: a change there fails here until the file is computed again (its learning code is
    pinned by the source hash, its task by the fingerprint)."""
    import dataclasses
    from pathlib import Path

    found = 0
    for path in sorted((Path(__file__).resolve().parents[1] / "results").glob("*.json")):
        data = json.loads(path.read_text())
        if data.get("experiment") != "paper":
            continue
        fields = {f.name for f in dataclasses.fields(experiment.ExperimentSpec)}
        spec = experiment.ExperimentSpec(**{k: v for k, v in data["spec"].items() if k in fields})
        record = json.loads(json.dumps(experiment._spec_record(spec, spec.env())))
        for key in ("spec", "task", "configs", "help", "pbt"):
            assert record[key] == data[key], f"{path.name}: its {key} is not what the code gives today"
        found += 1
    assert found >= 4


def test_bad_experiment_input_is_refused_before_torch_loads(tmp_path):
    """Through the command line: a bad flag, a corrupt --out and too many seeds for the
    memory are each refused in one line with torch never imported."""
    import os
    import subprocess
    import sys

    (tmp_path / "r.json").write_text("{not json")
    code = ("import sys; from portdock.cli import main; "
            "codes = [main(['experiment', 'paper', *a.split()]) for a in sys.argv[1:]]; "
            "assert codes == [2] * len(codes), codes; assert 'torch' not in sys.modules, 'torch loaded'")
    proc = subprocess.run([sys.executable, "-c", code, "--arms ,", "--quick --seeds 5", "--out r.json",
                           "--seeds 1000000 --out new.json", "--seeds 99999999999999999999"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 5 and all(line.startswith("portdock: error: ") for line in lines), proc.stderr
    assert "Traceback" not in proc.stderr and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_the_help_says_how_quick_meets_explicit_counts(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["experiment", "--help"])
    assert exit_.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "giving any of them together with --quick is refused" in text
    assert "--seeds without a baseline arm" in text and "exit status 2" in text


def test_the_baselines_train_at_the_best_rate_of_their_sweep():
    """TUNED_ALPHA is what best_alphas reads from the sweep's files, and the spec applies it."""
    from pathlib import Path

    rows = {}
    for name in ("reward_alone.json", "reward_alone_baselines.json"):
        data = json.loads((Path(__file__).resolve().parents[1] / "benchmarks" / "results" / name).read_text())
        rows.update({row[0]: row for table in data["tables"] for row in table["rows"]})
    assert experiment.best_alphas(rows) == experiment.TUNED_ALPHA
    # the rule on known rows: most seeds near-optimal first, then the fewest median env steps
    toy = {"dqn_alpha_025": ["", "", "3 of 3", "350,000 [1-2]"], "dqn": ["", "", "2 of 3", "100,000 [1-n.r.]"],
           "dqn_alpha_075": ["", "", "3 of 3", "300,000 [1-2]"], "uniform_alpha_025": ["", "", "0 of 3", "n.r."],
           "uniform": ["", "", "0 of 3", "n.r."], "uniform_alpha_075": ["", "", "1 of 3", "400,000 [1-n.r.]"],
           "alpha_02": ["", "", "3 of 3", "200,000 [1-2]"], "base": ["", "", "3 of 3", "200,000 [1-2]"],
           "alpha_075": ["", "", "3 of 3", "250,000 [1-2]"]}
    assert experiment.best_alphas(toy) == {"dqn": 0.75, "ddqn": 0.75, "ddqn_per": 0.2}
    pm = experiment.ExperimentSpec().env().unwrapped.port_map
    for arm, alpha in experiment.TUNED_ALPHA.items():
        tuned = experiment.ExperimentSpec().config(arm, pm)
        default = experiment.ExperimentSpec(rates="default").config(arm, pm)
        assert tuned.learning_rate == alpha * tuned.batch_size
        assert default == experiment.improved.learner_config(arm, pm)
    assert experiment.ExperimentSpec().config("improved", pm) == experiment.improved.learner_config("improved", pm)
    with pytest.raises(ValueError, match="rates"):
        experiment.ExperimentSpec(rates="best")


def test_the_command_prints_the_improved_learner_as_populations_never_pooled():
    """One line per population (first member, median member, members that count, spread), then the medians."""
    from portdock.cli.commands import population_table

    def scored(worst):
        n = len(worst)
        return {"eval/step": [1000 * (i + 1) for i in range(n)], "eval/score": [[w, 1.0] for w in worst],
                "eval/success": [[1.0, 1.0]] * n, "eval/near_optimal": [w >= 0.98 for w in worst]}

    never, early, late = scored([0.5] * 8), scored([0.99] * 8), scored([0.5] * 4 + [0.99] * 4)
    data = {"units": {"dqn": {"arm": "dqn", "histories": [early]},
                      "improved/pop0": {"arm": "improved", "histories": [early, late, never]},
                      "improved/pop1": {"arm": "improved", "histories": [never, never, never]}}}
    lines = population_table(data).splitlines()
    assert lines[1].split() == ["pop0", "3", "k", "7", "k", "2/3", "0.490"]  # counts at 3 000 and 7 000
    assert lines[2].split() == ["pop1", "n.r.", "n.r.", "0/3", "0.000"]
    assert lines[3].startswith("1 of 2 populations") and len(lines) == 4
