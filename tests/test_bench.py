"""benchmarks/bench.py: the benchmarks' shared report helpers and their files, on known answers."""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from portdock import world, PortDockingEnv
from portdock.exact.evaluation import Scorer

ROOT = Path(__file__).resolve().parents[1]


def _load_bench():
    """benchmarks/bench.py as the module ``bench`` (the scripts import it from their own folder)."""
    spec = importlib.util.spec_from_file_location("bench", ROOT / "benchmarks" / "bench.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = _load_bench()


def test_best_of_calls_once_more_for_the_warm_up_and_keeps_the_fastest():
    calls = []
    wall, cpu = bench.best_of(lambda: calls.append(1), repeats=4)
    assert len(calls) == 5 and 0 <= wall < 1 and 0 <= cpu < 1
    calls.clear()
    bench.best_of(lambda: calls.append(1), repeats=2, warmup=False)
    assert len(calls) == 2
    with pytest.raises(ValueError, match="repeats"):
        bench.best_of(lambda: None, 0)


def test_censored_median_counts_runs_that_never_got_there_as_longest():
    assert bench.censored_median([3, None, 1]) == 3.0  # sorted 1, 3, never: the middle one
    assert bench.censored_median([4, 2, None, None]) == math.inf  # the median falls on a censored run
    assert bench.censored_median([4, 2, 10, None]) == 7.0  # average of the two middle ones


def test_table_aligns_numbers_right_and_text_left():
    text = bench.table([("DQN", 1234.5, None), ("Double DQN", 7.0, math.inf)], ["learner", "steps", "s"],
                       [None, ",.0f", ".1f"])
    assert text.splitlines() == ["learner     steps      s",
                                 "----------  -----  -----",
                                 "DQN         1,234      -",
                                 "Double DQN      7  never"]


def test_timed_scorer_scores_like_the_scorer_and_marks_each_policy():
    env = PortDockingEnv(world.training_harbour(), wind="low")
    scorer = Scorer(env)
    timed = bench.TimedScorer(scorer)
    policies = np.zeros((3, env.model.n_states), dtype=np.int64)
    policies[1] = 3
    got, want = timed.many(policies), scorer.many(policies)
    for g, w in zip(got, want):
        np.testing.assert_array_equal(g.score, w.score)
    assert len(timed.marks) == 3 and timed.marks[0] == timed.marks[2]  # one call, one mark per policy
    np.testing.assert_array_equal(timed(policies[1]).score, want[1].score)
    assert len(timed.marks) == 4 and timed.marks[3][2] >= timed.marks[0][2]  # scoring time only grows
    assert timed.g_star is scorer.g_star  # the wrapped scorer's attributes


def test_a_record_writes_its_tables_command_machine_load_and_dates(tmp_path):
    out = tmp_path / "figures.json"
    record = bench.Record(ROOT / "benchmarks" / "replay.py", ["--quick"], variant="quick", out=out)
    assert record.setting("run", "quick") == "run     : quick"
    text = record.table([("ours", 1234.5, "2.00x"), ("naive", 7.0, None)], ["buffer", "calls/s", "vs ours"],
                        [None, ",.0f", None], title="Calls", notes=["a note"])
    assert text.splitlines()[2] == "ours      1,234    2.00x"
    assert record.save() == out
    data = json.loads(out.read_text())
    assert data["command"] == "python benchmarks/replay.py --quick"
    assert data["benchmark"] == "replay" and data["variant"] == "quick" and data["format"] == bench.FORMAT
    assert data["description"].startswith("Throughput of prioritized replay")
    assert data["tables"] == [{"title": "Calls", "columns": ["buffer", "calls/s", "vs ours"],
                               "rows": [["ours", "1,234", "2.00x"], ["naive", "7", "-"]],
                               "numeric": [False, True, True], "notes": ["a note"]}]
    assert set(data["machine"]) >= {"cpu", "cores", "python", "numpy", "torch", "torch_threads"}
    assert len(data["load"]["start"]) == 3 and len(data["load"]["end"]) == 3
    assert data["started"] <= data["finished"] and data["started"][:2] == "20"
    assert data["settings"] == {"run": "quick"}


def test_the_page_shows_each_file_as_a_table_and_names_the_commands_of_the_others(tmp_path):
    record = bench.Record(ROOT / "benchmarks" / "replay.py", [], out=tmp_path / "replay.json")
    record.table([("ours | sum tree", 20000.0)], ["buffer", "calls/s"], [None, ",.0f"])
    record.save()
    text = bench.page(tmp_path)
    assert text.startswith("# Benchmarks\n")
    assert "- command: `python benchmarks/replay.py`" in text
    assert "| buffer | calls/s |\n| --- | ---: |\n| ours \\| sum tree | 20,000 |" in text  # | escaped
    assert f"- load average at the start: {' / '.join(f'{v:g}' for v in record.data['load']['start'])}" in text
    missing = text.split("## Not recorded on this page")[1]
    assert "`python benchmarks/env_throughput.py`" in missing and "`replay`" not in missing
    assert "`results/paper_experiment.json`" in missing


def test_the_books_benchmarks_page_is_generated_from_the_files():
    # a benchmark run rewrites the page; after editing a file by hand, run `python benchmarks/bench.py`
    assert bench.PAGE.read_text(encoding="utf-8") == bench.page(), "run `python benchmarks/bench.py`"


def test_nothing_in_the_package_or_the_book_imports_the_benchmarks_helper():
    for path in [*(ROOT / "portdock").rglob("*.py"), *(ROOT / "book").glob("*.ipynb")]:
        text = path.read_text(encoding="utf-8")
        assert "import bench" not in text and "portdock.bench" not in text and "from bench" not in text, path
