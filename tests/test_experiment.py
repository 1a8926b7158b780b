"""portdock.experiment: the convergence experiment is resumable and refuses foreign results."""

import json

import pytest

from portdock import experiment, results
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
                            **{**real(self, arm, pm).__dict__, "hidden": (16,), "n_envs": 4, "eval_every": 400,
                               "learning_starts": 200, "buffer_size": 1_000}))
    monkeypatch.setattr(experiment.ExperimentSpec, "pbt",
                        lambda self, p: experiment.improved.improved_pbt(p, members=self.members, interval=50))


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
    assert experiment.main(["paper", "--arms", "dqn,ppo", "--out", str(tmp_path / "x.json")]) == 2
    assert "unknown learner 'ppo'" in capsys.readouterr().err
    assert experiment.main(["paper", "--seeds", "0", "--out", str(tmp_path / "x.json")]) == 2
    assert "seeds must be a positive" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
