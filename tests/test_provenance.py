"""portdock.provenance: the command without paths, which files were dirty, the source hash of the code alone."""

from pathlib import Path

import pytest

from portdock import provenance as prov
from portdock.provenance import provenance

ROOT = Path(__file__).resolve().parent.parent


def test_provenance_names_the_command_without_paths():
    p = provenance(["python benchmarks/paper_experiment.py", "--seeds", "10"])
    assert p["command"] == "python benchmarks/paper_experiment.py --seeds 10"
    assert set(p["machine"]) >= {"cpu", "cores", "python", "torch", "numpy", "blas", "blas_threads"}
    assert p["dirty"] is None or isinstance(p["dirty"], list)
    assert len(p["source_hash"]) == 16


def test_the_source_hash_ignores_documentation_and_sees_code():
    from portdock.provenance import _code_only

    base = 'def f(x):\n    """Doc."""\n    return x + 1\n\nTABLE_II = ("a",)\n'
    same = 'def f(x):\n    """Other words."""\n    # a comment\n    return x + 1\n\nTABLE_II = ("b", "c")\n'
    other = 'def f(x):\n    """Doc."""\n    return x + 2\n\nTABLE_II = ("a",)\n'
    assert _code_only(base) == _code_only(same)
    assert _code_only(base) != _code_only(other)


def test_the_hash_covers_the_dynamics_the_planner_and_the_analysis():
    paths = set(prov.hashed_paths())
    for module in ("world/model", "world/wind", "world/expansion", "exact/values", "exact/paths", "exact/evaluation",
                   "learn/dqn", "learn/targets", "stats/runs", "stats/arms", "results"):
        assert f"portdock/{module}.py" in paths
    assert all((ROOT / p).is_file() for p in paths)


def test_results_in_the_checkout_are_refused_while_hashed_code_is_dirty(monkeypatch, tmp_path):
    monkeypatch.setattr(prov, "dirty_paths", lambda: ["README.md", "portdock/learn/dqn.py"])
    with pytest.raises(prov.ProvenanceError, match=r"portdock/learn/dqn.py has uncommitted changes .*x.json"):
        provenance(["python x"], out=ROOT / "results" / "x.json")
    provenance(["python x"], out=tmp_path / "x.json")  # outside the checkout: written, and says so
    monkeypatch.setattr(prov, "dirty_paths", lambda: ["README.md", "book/03_dqn.ipynb"])
    assert provenance(["python x"], out=ROOT / "results" / "x.json")["command"] == "python x"  # docs only


def test_the_record_names_the_dirty_files(monkeypatch):
    monkeypatch.setattr(prov, "dirty_paths", lambda: ["portdock/cli/args.py"])
    monkeypatch.setattr(prov, "_git", lambda *args: "abc123\n" if args[0] == "rev-parse" else "")
    record = provenance(["python x"])
    assert record["commit"] == "abc123+dirty" and record["dirty"] == ["portdock/cli/args.py"]


#: Package modules of the learning, planning and analysis layers that the hash leaves out, and why.
NOT_HASHED = {
    "learn/__init__": "names only", "stats/__init__": "names only", "exact/__init__": "names only",
    "learn/cache": "where trained runs are kept, not what they compute",
    "learn/checkpoint": "how a learner's state is written to a file",
    "learn/qtable": "reading a trained agent's values out",
    "learn/mapnet": "the zero-shot stretch's network: only benchmarks/results/zero_shot.json depends on it, and it "
                    "records the module's own hash (tests/test_mapnet.py checks it)", "learn/table2": "Table II's record (documentation)",
    "world/__init__": "names only",
    "world/coast": "a map's outline: the map is pinned by the task fingerprint",
    "world/generator": "makes maps: pinned by the task fingerprint",
    "world/imaging": "reads maps from images: pinned by the task fingerprint",
    "world/portmap": "the map: pinned by the task fingerprint", "world/ports": "the bundled maps: fingerprinted",
}
#: Layers left out whole, and why.
LAYERS_NOT_HASHED = {"route": "the B-spline route drawn from a policy (chapter 10): no results file depends on it"}


def test_a_new_learning_module_is_hashed_or_excused():
    """A module added to learn/, stats/ or exact/ makes the results stale unless it is named here with a reason."""
    hashed = set(prov.hashed_paths())
    seen = set()
    for layer in ("learn", "stats", "exact", "world", "route"):
        paths = sorted((ROOT / "portdock" / layer).glob("*.py"))
        assert paths, f"portdock/{layer}/ has no modules"
        for path in paths:
            name = f"{layer}/{path.stem}"
            seen.add(name)
            excused = name in NOT_HASHED or layer in LAYERS_NOT_HASHED
            assert f"portdock/{name}.py" in hashed or excused, (
                f"portdock/{name}.py is neither in provenance.LEARNING_MODULES nor excused in NOT_HASHED")
    assert set(NOT_HASHED) <= seen, f"excused modules that do not exist: {sorted(set(NOT_HASHED) - seen)}"
