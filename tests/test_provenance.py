"""portdock.provenance: the command without paths, the source hash of the code alone, restamp."""

import json

import pytest

from portdock.provenance import provenance, restamp


@pytest.mark.parametrize("indent", [None, 1])
def test_restamp_changes_only_the_hash_and_its_note(tmp_path, indent):
    data = {"spec": {"seeds": 3}, "provenance": {"command": "python x", "source_hash": "a" * 16, "machine": {}},
            "units": [1.25, 2.5]}
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data, indent=indent))
    restamp(path, "a" * 16, "b" * 16, "moved, not changed")
    got = json.loads(path.read_text())
    assert got["provenance"]["source_hash"] == "b" * 16
    assert got["provenance"]["source_hash_note"] == "moved, not changed"
    del got["provenance"]["source_hash_note"]
    got["provenance"]["source_hash"] = "a" * 16
    assert got == data  # every other entry as it was
    restamp(path, "b" * 16, "c" * 16, "moved again")  # an earlier note is kept after the new one
    assert json.loads(path.read_text())["provenance"]["source_hash_note"] == \
        "moved again; before that: moved, not changed"
    with pytest.raises(ValueError, match="records source hash c{16}, not d{16}"):
        restamp(path, "d" * 16, "e" * 16, "wrong")


def test_provenance_names_the_command_without_paths():
    p = provenance(["python benchmarks/paper_experiment.py", "--seeds", "10"])
    assert p["command"] == "python benchmarks/paper_experiment.py --seeds 10"
    assert set(p["machine"]) >= {"cpu", "cores", "python", "torch", "numpy"}
    assert len(p["source_hash"]) == 16


def test_the_source_hash_ignores_documentation_and_sees_code():
    from portdock.provenance import _code_only

    base = 'def f(x):\n    """Doc."""\n    return x + 1\n\nTABLE_II = ("a",)\n'
    same = 'def f(x):\n    """Other words."""\n    # a comment\n    return x + 1\n\nTABLE_II = ("b", "c")\n'
    other = 'def f(x):\n    """Doc."""\n    return x + 2\n\nTABLE_II = ("a",)\n'
    assert _code_only(base) == _code_only(same)
    assert _code_only(base) != _code_only(other)
