"""The trained-agent cache: atomic entries, re-scoring on load, clear failures."""


import numpy as np
import pytest

from portdock.learn import cache as cache_mod


def _store(c, key="k1"):
    return c.store(key, np.array([[0, 1, 2]]), [0.5], [{"eval/step": [1]}], {"lineage": []}, seconds=1.5)


def test_roundtrip_and_rescore(tmp_path):
    c = cache_mod.AgentCache(tmp_path)
    _store(c)
    entry = c.load("k1", rescore=lambda p: [0.5])
    assert entry["policies"].tolist() == [[0, 1, 2]] and entry["seconds"] == 1.5
    assert entry["histories"] == [{"eval/step": [1]}] and entry["extra"] == {"lineage": []}
    assert c.load("absent") is None
    with pytest.warns(UserWarning, match="now score"):
        assert c.load("k1", rescore=lambda p: [0.4]) is None  # scores differently: not used


def test_corrupt_or_misnamed_entries_are_refused_with_a_warning(tmp_path):
    c = cache_mod.AgentCache(tmp_path)
    c.path("bad").write_bytes(b"not a checkpoint")
    with pytest.warns(UserWarning, match="training again"):
        assert c.load("bad") is None
    _store(c, "k1")
    c.path("k1").rename(c.path("k2"))
    with pytest.warns(UserWarning, match="another key"):
        assert c.load("k2") is None


def test_a_cache_that_is_not_a_writable_folder_says_what_to_do(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(cache_mod.CacheError, match="not a folder.*PORTDOCK_CACHE"):
        _store(cache_mod.AgentCache(blocker))
    assert blocker.read_text() == "x"  # nothing written over it


def test_location_follows_the_environment_variable(tmp_path, monkeypatch):
    monkeypatch.setenv(cache_mod.ENV_VAR, str(tmp_path / "c"))
    assert cache_mod.cache_dir() == tmp_path / "c"
    monkeypatch.delenv(cache_mod.ENV_VAR)
    assert cache_mod.cache_dir().name == "portdock"


def test_keys_change_with_any_part():
    a = cache_mod.entry_key(task="t", seeds=[0], source="s")
    assert a == cache_mod.entry_key(source="s", seeds=[0], task="t")  # order does not matter
    assert a != cache_mod.entry_key(task="t", seeds=[1], source="s")
    assert a != cache_mod.entry_key(task="t", seeds=[0], source="s2")
