"""portdock.results: reading results files, summarising them per arm, and the committed files."""

import json
from pathlib import Path

import numpy as np
import pytest

from portdock import results
from portdock.provenance import source_hash

RESULTS = Path(__file__).resolve().parents[1] / "results"


def _history(near, every=1_000, seconds_per_eval=2.0, score=0.99):
    """A history that is near-optimal at the evaluations ``near`` flags (one per eval, every ``every`` steps)."""
    n = len(near)
    return {"eval/step": [every * (i + 1) for i in range(n)], "eval/updates": [10 * (i + 1) for i in range(n)],
            "eval/seconds": [seconds_per_eval * (i + 1) for i in range(n)],
            "eval/near_optimal": list(near), "eval/score": [[score if f else 0.5, score if f else 0.4] for f in near]}


def _results(tmp_path, units, complete=True, hash_=None, name="r.json"):
    data = {"experiment": "paper", "format": results.FORMAT, "complete": complete, "units": units,
            "task": {"fingerprint": "x"}, "provenance": {"source_hash": hash_ or source_hash(), "command": "c"}}
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def test_summarize_counts_each_arm_on_known_histories(tmp_path):
    # DQN: one run counts at the 3rd evaluation (3 000 steps), one never; improved: at 4 000 and 5 000
    units = {"dqn/0": {"arm": "dqn", "histories": [_history([1, 1, 1, 0]), _history([0, 1, 0, 1])]},
             "improved/0": {"arm": "improved", "histories": [_history([0, 1, 1, 1, 1]),
                                                               _history([0, 0, 1, 1, 1])]}}
    summary = results.summarize(json.loads(_results(tmp_path, units).read_text()))
    assert list(summary) == ["dqn", "improved"]  # in the order of improved.LEARNERS
    dqn, imp = summary["dqn"], summary["improved"]
    assert (dqn["runs"], dqn["reached"], imp["reached"]) == (2, 1, 2)
    assert dqn["steps"] == [3_000, np.inf] and imp["steps"] == [4_000, 5_000]
    assert dqn["seconds"] == [6.0, np.inf] and dqn["per_learner_s"] == [3.0, np.inf]  # 2 learners in the unit
    assert imp["median_steps"].value == 4_500
    assert imp["population_best_steps"] == [4_000] and imp["population_median_steps"] == [4_500]
    table = results.format_summary(summary)
    assert "DQN" in table and "1/2" in table and "2/2" in table


def test_load_results_refuses_what_cannot_be_used_in_one_line(tmp_path):
    units = {"dqn/0": {"arm": "dqn", "histories": [_history([1, 1, 1])]}}
    assert results.load_results(_results(tmp_path, units))["complete"]
    for path, message in [(_results(tmp_path, units, complete=False, name="unfinished.json"), "unfinished"),
                          (_results(tmp_path, units, hash_="0" * 16, name="stale.json"), "other learning code"),
                          (tmp_path / "none.json", "no results file")]:
        with pytest.raises(results.ResultsError, match=message):
            results.load_results(path)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(results.ResultsError, match="cannot read"):
        results.load_results(tmp_path / "bad.json")
    assert results.arm_histories(json.loads(_results(tmp_path, units).read_text())) == \
        {"dqn": units["dqn/0"]["histories"]}


def test_committed_results_match_the_learning_code():
    # results computed by other learning code must be recomputed, not left in the book
    assert (RESULTS / "paper_experiment.json").is_file(), "results/paper_experiment.json is missing"
    files = [RESULTS / "paper_experiment.json", *sorted(RESULTS.glob("help_*.json")), *sorted(RESULTS.glob("eq7.json")),
             *sorted(RESULTS.glob("pbt_exact.json")), *sorted(RESULTS.glob("unseen_ports.json"))]
    assert len(files) == 5  # the main experiment, the chart_q condition, eq. (7), the oracle's PBT, the unseen ports
    for path in files:
        data = json.loads(path.read_text())
        assert data["provenance"]["source_hash"] == source_hash(), (
            f"{path.name} was computed by other learning code ({data['provenance']['source_hash']}, now "
            f"{source_hash()}): run `{data['provenance']['command']}` again")
