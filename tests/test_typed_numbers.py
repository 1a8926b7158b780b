"""The typed-number check: it finds digits typed into prose and passes glued ones."""

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_typed_numbers", ROOT / "tools" / "check_typed_numbers.py")
check = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check)


def _notebook(tmp_path, *markdown):
    cells = [{"cell_type": "markdown", "metadata": {}, "source": m} for m in markdown]
    cells.insert(1, {"cell_type": "code", "metadata": {}, "source": "x = 17", "outputs": [],
                     "execution_count": None})
    path = tmp_path / "nb.ipynb"
    path.write_text(json.dumps({"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 5}))
    return path


def test_a_typed_result_is_found_with_its_cell_and_sentence(tmp_path):
    path = _notebook(tmp_path, "# Title\n\nIntro.", "The learner docked in 14 of 15 runs. Fine.")
    found = list(check.findings(path))
    assert [(cell, number) for cell, number, _ in found] == [(2, "14"), (2, "15")]
    assert found[0][2] == "The learner docked in 14 of 15 runs."
    assert check.main([str(path)]) == 1


def test_glued_numbers_references_math_and_code_pass(tmp_path):
    path = _notebook(
        tmp_path,
        "It docked in {glue:text}`docked` of {glue:}`runs` runs (eq. 5, Fig. 3, Table II, "
        "chapter 4, Algorithm 1, line 10).",
        "The update $Q \\leftarrow Q + 0.5\\,\\delta$ and `SEEDS = range(5, 20)` and\n\n"
        "$$x = 3$$\n\n```python\ny = 12\n```\n\nThe step cost is -0.1, the discount $\\gamma = 0.99$.",
        "## Exercises\n\n1. Try 25, 250 and 2 500 updates.")
    assert list(check.findings(path)) == []
    assert check.main([str(path)]) == 0


def test_a_typed_threshold_is_found_now_that_it_is_glued(tmp_path):
    path = _notebook(tmp_path, "A run counts once it has scored at least 0.98 from both starts.")
    assert [n for _, n, _ in check.findings(path)] == ["0.98"]


def test_a_note_keeps_its_prose_checked(tmp_path):
    path = _notebook(tmp_path, "Text.\n\n```{note}\nThe gap was 0.37 in this run.\n```")
    assert [n for _, n, _ in check.findings(path)] == ["0.37"]


def test_missing_notebook_is_one_clear_line(tmp_path, capsys):
    assert check.main([str(tmp_path / "nope.ipynb")]) == 2
    assert "no such notebook" in capsys.readouterr().err


@pytest.mark.parametrize("notebook", sorted((ROOT / "book").glob("*.ipynb")), ids=lambda p: p.name)
def test_the_book_types_no_numbers_about_runs(notebook):
    found = [f"cell {cell}: {number} in: {sentence}" for cell, number, sentence in check.findings(notebook)]
    assert not found, f"{notebook.name}: typed numbers (glue them):\n" + "\n".join(found)
