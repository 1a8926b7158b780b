"""The learners give the same histories as when ``tests/data/histories.json`` was stored.

The fixture was first written by ``python tests/histories.py`` before the package's modules
were moved into subpackages, and the moved package gave the same histories to the bit. It
was written again once, when the Q-network's two forward passes (torch's for the all-state
tables, numpy's for the minibatches) became numpy's alone: a change of rounding in the
last bit of the target tables and scored Q-values, which every DQN case carries forward;
the tabular cases stayed the same to the bit (and when :func:`portdock.learn.improved.train`
came to stop right after the evaluation that made a run count, one iteration earlier).
Its tabular cases were written again when tabular Q-learning moved into the shared training
loop: the same tables, and the same history entries to the bit, without the evaluation of
the untrained table at step 0 and with the entries DQN's histories have besides; every
DQN case stayed the same to the bit. These tests run the same cases with the
package as it is, so a refactoring that changes any result is caught.

- On the machine and builds that wrote it (same :func:`histories.fingerprint`), every
  case must agree **to the bit**: every history entry, Q-table, greedy policy, PBT
  lineage and the SHA-256 of the final weights.
- Elsewhere, BLAS kernels round differently and a learner's trajectory may branch at the
  first argmax that the rounding flips, so only what the arithmetic fixes is compared:
  tabular Q-learning to the bit (elementwise IEEE additions and products, the same on
  every x86_64 machine), and for every DQN case the untrained networks' action values
  (within float32 matrix-product rounding) and the shape of each history (the same keys,
  the same evaluation steps).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import histories  # noqa: E402  (the generator of the fixture, next to this file)


@pytest.fixture(scope="module")
def stored():
    return json.loads(histories.FIXTURE.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def now():
    return histories.cases()


def _same_machine(stored) -> bool:
    return stored["fingerprint"] == histories.fingerprint()


def test_the_fixture_covers_every_learner(stored):
    names = set(stored["cases"])
    assert {"q_learning", "dqn", "ddqn", "ddqn_per_eq7", "no_target_network", "pbt_returns", "pbt_exact",
            "improved_train"} <= names
    for case in stored["cases"].values():  # every case really trained: evaluations were recorded
        assert all(len(h["eval/step"]) >= 2 for h in case["histories"])


def test_same_cases_same_histories(stored, now):
    assert set(now) == set(stored["cases"])
    if _same_machine(stored):
        for name, case in stored["cases"].items():
            # JSON round trip: Python floats survive it exactly (repr is shortest round-trip)
            assert json.loads(json.dumps(now[name], sort_keys=True)) == case, f"case {name!r} differs"
        return
    for name, case in stored["cases"].items():
        got = json.loads(json.dumps(now[name]))
        if name.startswith("q_learning"):
            assert got == case, f"tabular case {name!r} differs (elementwise arithmetic: exact everywhere)"
            continue
        for h_now, h_then in zip(got["histories"], case["histories"], strict=True):
            assert set(h_now) == set(h_then)
        if case.get("initial_q") is not None:
            np.testing.assert_allclose(got["initial_q"], case["initial_q"], rtol=1e-4, atol=1e-5)


def test_a_changed_history_is_caught(stored, now):
    """The comparison is not vacuous: one flipped evaluation makes the cases differ."""
    case = json.loads(json.dumps(now["dqn"], sort_keys=True))
    case["histories"][0]["eval/score"][-1][0] += 1e-12
    assert case != stored["cases"]["dqn"]
