"""portdock.learn.loop: evaluations at the budget's end, argument checks, Ctrl-C saves and stops."""

import dataclasses

import pytest

from portdock.learn.dqn import DQN
from portdock.exact.evaluation import first_near_optimal
from portdock.learn.runs import Interrupted, signal_guard

from dqn_cases import small_env, TINY


def test_the_final_weights_are_scored_when_the_budget_ends_between_evaluations():
    cfg = dataclasses.replace(TINY, total_steps=1_000, eval_every=300)
    agent = DQN(small_env(), cfg, seeds=[0])
    h = agent.run(progress=False)[0]
    assert h["eval/step"] == [300, 600, 900, 1_000]
    assert h["eval/score"][-1] == agent.scorer(agent.greedy_policies()[0]).score.tolist()
    again = agent.run(progress=False)[0]  # nothing left to train: no second final evaluation
    assert again["eval/step"] == [300, 600, 900, 1_000]


def test_bad_run_and_learner_arguments_are_refused():
    env = small_env()
    with pytest.raises(ValueError, match="checkpoint_every"):
        DQN(env, TINY, seeds=[0]).run(progress=False, checkpoint_path="x.pt", checkpoint_every=-5)
    with pytest.raises(ValueError, match="learning_rates must be 2 positive numbers"):
        DQN(env, TINY, seeds=[0, 1], learning_rates=[1e-3])
    with pytest.raises(ValueError, match="learning_rates"):
        DQN(env, TINY, seeds=[0, 1], learning_rates=[1e-3, -1e-3])
    with pytest.raises(ValueError, match="consecutive"):
        first_near_optimal({"eval/near_optimal": [False], "eval/step": [1]}, consecutive=0)


@pytest.fixture
def sigint_as_in_a_terminal():
    """Python's own Ctrl-C handler for the test, whatever the runner inherited.

    A test run started in the background (``cmd &`` in a script) inherits an ignored SIGINT,
    which the loop rightly leaves alone; the handler is put back afterwards.
    """
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_ctrl_c_finishes_the_iteration_saves_and_raises(tmp_path, sigint_as_in_a_terminal):
    import os
    import signal

    env = small_env()
    agent = DQN(env, TINY, seeds=[0])

    def interrupt(a):
        if a.step == 640:
            os.kill(os.getpid(), signal.SIGINT)
        return False

    with pytest.raises(Interrupted, match="640 env steps") as info:
        agent.run(progress=False, checkpoint_path=tmp_path / "agent.pt", callback=interrupt)
    assert info.value.agent is agent and info.value.checkpoint == tmp_path / "agent.pt"
    assert isinstance(info.value, KeyboardInterrupt)  # what a caller that does not know it catches
    assert DQN.load(tmp_path / "agent.pt", env).step == 640  # saved where it stopped
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handler restored


def test_an_ignored_ctrl_c_stays_ignored():
    import signal

    before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with signal_guard() as guard:
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # a background job's choice is kept
        assert guard.signal is None and signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before)
