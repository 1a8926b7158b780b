"""portdock.learn.runs: the one signal guard, and improved.train stopping on it and resuming any learner."""

import dataclasses
import json
import os
import signal

import pytest

from portdock import world
from portdock.learn import improved
from portdock.learn.runs import Interrupted, signal_guard


@pytest.fixture
def default_signals():
    """Python's own handlers for SIGINT and SIGTERM during the test, whatever the runner inherited."""
    before = {s: signal.signal(s, h) for s, h in ((signal.SIGINT, signal.default_int_handler),
                                                  (signal.SIGTERM, signal.SIG_DFL))}
    yield
    for s, h in before.items():
        signal.signal(s, h)


def test_a_first_signal_is_noted_a_second_gives_up_and_the_handlers_come_back(default_signals, capsys):
    with signal_guard() as guard:
        os.kill(os.getpid(), signal.SIGTERM)
        assert guard.signal == signal.SIGTERM
        assert "stopping at the end of this iteration" in capsys.readouterr().err
        with signal_guard() as inner:  # the loop's guard inside the command line's: the same one
            assert inner is guard
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_an_ignored_signal_is_left_alone_unless_the_program_claims_it(default_signals):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with signal_guard() as guard:
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    with signal_guard(message=False, claim=True) as guard:
        os.kill(os.getpid(), signal.SIGINT)
        assert guard.signal == signal.SIGINT
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


def _tiny(**kw):
    base = dict(total_steps=1_200, learning_starts=200, eval_every=400, n_envs=4, buffer_size=2_000)
    return improved.learner_config("improved", **{**base, **kw})


def _signal_at(step: int, sig=signal.SIGTERM):
    """An ``on_start`` for :func:`improved.train` that sends ``sig`` once the run reaches ``step``."""
    def on_start(runner):
        inner = runner.after_iteration

        def after(agent):
            if agent.step == step:
                os.kill(os.getpid(), sig)
            return inner(agent)
        runner.after_iteration = after
    return on_start


def test_a_population_stopped_by_a_signal_resumes_exactly_with_its_record(tmp_path, default_signals):
    env = improved.paper_task(world.training_harbour())
    cfg, pbt = _tiny(), improved.improved_pbt(members=3, interval=50)
    straight = improved.train(env, "improved", [1], config=cfg, pbt=pbt, progress=False)
    path, record = tmp_path / "agent.pt", tmp_path / "run.json"
    command = ["train", "--learner", "improved", "--checkpoint-dir", str(tmp_path)]
    with pytest.raises(Interrupted, match="600 env steps") as info:
        improved.train(env, "improved", [1], config=cfg, pbt=pbt, progress=False, checkpoint_path=path,
                       record=record, command=command, on_start=_signal_at(600))
    assert info.value.agent.step == 600 and info.value.checkpoint == path
    saved = json.loads(record.read_text())
    assert saved["status"] == "interrupted" and saved["env_steps"] == 600 and saved["until"] == 1_200
    assert saved["resume"].endswith(f"--checkpoint-dir {tmp_path} --resume") and "--learner improved" in saved["resume"]
    # None: the checkpoint's seed, config and PBT settings
    resumed = improved.train(env, "improved", None, progress=False, checkpoint_path=path, resume=True,
                             record=record)
    assert resumed.agent.step == 1_200 and json.loads(record.read_text())["status"] == "finished"
    assert resumed.extra["lineage"] == straight.extra["lineage"]
    strip = lambda h: {k: v for k, v in h.items() if k not in ("eval/seconds", "charts/SPS")}  # noqa: E731
    assert [strip(h) for h in resumed.histories] == [strip(h) for h in straight.histories]
    with pytest.raises(ValueError, match="other settings"):
        improved.train(env, "improved", [2], progress=False, checkpoint_path=path, resume=True)


def test_a_signal_in_the_last_iteration_lets_the_run_finish(tmp_path, default_signals):
    env = improved.paper_task(world.training_harbour())
    cfg = dataclasses.replace(_tiny(total_steps=400), **improved.ARM_CHANGES["ddqn"])

    def on_start(runner):
        os.kill(os.getpid(), signal.SIGINT)  # arrives before the loop: it stops after its first iteration

    with signal_guard(message=False):
        with pytest.raises(Interrupted, match="4 env steps"):
            improved.train(env, "ddqn", [0], config=cfg, progress=False, on_start=on_start)
    with signal_guard(message=False):
        cfg4 = dataclasses.replace(cfg, total_steps=4, eval_every=4)
        t = improved.train(env, "ddqn", [0], config=cfg4, progress=False, on_start=on_start)
    assert t.agent.step == 4 and t.histories[0]["eval/step"] == [4]
