"""The chapters' code reads like the method: no bracket-only lines, one setup call per chapter."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = sorted((ROOT / "book").glob("*.ipynb"))

#: a line that is only closing brackets (and a comma, colon or comment): what a formatter
#: leaves when it explodes a call that carries a trailing comment
BRACKET_ONLY = re.compile(r"^\s*[\)\]\}]+[,;:]?\s*(#.*)?$")
#: what :func:`portdock.plotting.setup_chapter` does, written out again in a chapter
INLINE_SETUP = re.compile(r"use_book_style\(|set_num_threads\(|NEAR_OPTIMAL_S(CORE|UCCESS)|glue\(\"near_s")


def code_lines(notebook):
    """``(cell index, line)`` of every line of the notebook's code cells."""
    cells = json.loads(notebook.read_text())["cells"]
    return [(i, line) for i, cell in enumerate(cells) if cell["cell_type"] == "code"
            for line in "".join(cell["source"]).splitlines()]


def test_the_pattern_knows_a_bracket_only_line():
    assert all(BRACKET_ONLY.match(s) for s in [")", "    ),", "]", "})", "  ):", ")  # a comment"])
    assert not any(BRACKET_ONLY.match(s) for s in ["f(x)", "    x)", "# )", "print(')')", ""])


@pytest.mark.parametrize("notebook", CHAPTERS, ids=lambda p: p.name)
def test_no_bracket_only_lines(notebook):
    found = [f"cell {i}: {line!r}" for i, line in code_lines(notebook) if BRACKET_ONLY.match(line)]
    assert not found, f"{notebook.name}: lines that are only a closing bracket:\n" + "\n".join(found)


@pytest.mark.parametrize("notebook", CHAPTERS, ids=lambda p: p.name)
def test_one_setup_call_and_no_inline_setup(notebook):
    lines = code_lines(notebook)
    calls = [i for i, line in lines if line.strip() == "plotting.setup_chapter()"]
    assert len(calls) == 1, f"{notebook.name}: plotting.setup_chapter() called {len(calls)} times"
    inline = [f"cell {i}: {line.strip()}" for i, line in lines if INLINE_SETUP.search(line)]
    assert not inline, f"{notebook.name}: setup_chapter's work done inline:\n" + "\n".join(inline)
