"""The assembled learner: its arms, its preset and Table II, its budget, training and the cache."""

import dataclasses

import numpy as np
import pytest

from portdock import world
from portdock.learn import improved, table2
from portdock.learn.cache import AgentCache

TABLE_II_NAMES = {"minibatch", "replay memory size", "discount factor", "initial learning rate",
                  "initial exploration", "iterations in model update", "parallel nodes", "α", "β",
                  "Q-network", "optimizer", "Huber threshold", "reward scale", "multi-step returns"}


def test_table_ii_names_every_value_and_says_why_where_changed():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from reward_alone import VARIANTS

    assert {row.parameter for row in table2.TABLE_II} == TABLE_II_NAMES
    for row in table2.TABLE_II:
        assert row.why and (row.kept == (row.paper == row.here) or row.parameter == "parallel nodes")
        assert set(row.measured) <= set(VARIANTS), row.parameter
    cfg, pbt = improved.learner_config("improved"), improved.improved_pbt()
    rows = {r.parameter: r for r in table2.TABLE_II}
    assert str(cfg.batch_size) == rows["minibatch"].here and cfg.updates_per_iteration * cfg.batch_size == 32 * cfg.n_envs
    assert cfg.alpha == cfg.beta == 0.5 and cfg.epsilon_start == 1.0 and cfg.epsilon_end == 0.1
    assert f"{cfg.buffer_size:,}".replace(",", " ") == rows["replay memory size"].here
    assert str(cfg.gamma) == rows["discount factor"].here and str(cfg.huber_delta) == "100.0"
    assert (cfg.network, cfg.optimizer, cfg.learning_rate / cfg.batch_size) == ("table", "sgd", 0.5)
    assert pbt.members == 10 and pbt.truncation == 0.2 and pbt.perturb == (0.8, 1.2) and pbt.eval_episodes == 10
    assert pbt.lr_range == (0.25 * 64, 0.75 * 64) and rows["initial learning rate"].here == "α 0.25 .. 0.75"
    r = improved.paper_task().unwrapped.model.rewards
    assert rows["reward scale"].here == f"berth +{r.goal:g}, step {r.step:g}, collision {r.collision:g}"
    assert pbt.ranking == "returns" and rows["iterations in model update"].here == \
        f"{pbt.interval:,} and {cfg.target_update_period}".replace(",", " ")


def test_the_arms_differ_only_in_what_the_paper_changes():
    configs = {a: improved.learner_config(a) for a in improved.LEARNERS}
    base = dataclasses.asdict(configs["ddqn_per"])
    diffs = {a: {k for k, v in dataclasses.asdict(c).items() if base[k] != v} for a, c in configs.items()}
    assert diffs == {"dqn": {"target", "prioritized"}, "ddqn": {"prioritized"}, "ddqn_per": set(),
                     "improved": {"epsilon"}}
    assert configs["improved"].epsilon == "paper" and configs["dqn"].target == "dqn"


def test_unknown_learner_is_one_clear_line():
    with pytest.raises(ValueError, match="unknown learner 'ppo'; choose one of dqn, ddqn, ddqn_per, improved"):
        improved.learner_config("ppo")


def test_budget_grows_with_the_water_cells():
    small, marina = world.training_harbour(), world.bundled()
    assert improved.default_budget(small) == 300_000  # the floor: 149 water cells
    assert improved.default_budget(marina) == 200 * 2_540 == 200 * int(marina.water.sum())
    assert improved.learner_config("dqn", marina).total_steps == improved.default_budget(marina)


def test_the_discount_is_the_first_whose_optimum_is_near_optimal():
    """On the marina the optimum of gamma = 0.99 is near-optimal (0.9986); on generated port 10004
    under medium wind it loiters (0.385) while that of 0.995 docks (0.9995)."""
    assert improved.choose_gamma(improved.paper_task()) == 0.99
    small = improved.paper_task(world.generate(10004, 20, 28))
    assert improved.choose_gamma(small) == 0.995
    assert improved.choose_gamma(small, candidates=(0.99,)) == 0.99  # none is: the last candidate
    assert improved.port_config("improved", small).gamma == 0.995
    assert improved.port_config("improved", small, gamma=0.9).gamma == 0.9  # a given gamma is kept


def test_the_default_learns_from_the_reward_alone():
    from portdock.learn.config import HELP, help_of

    for arm in improved.LEARNERS:
        cfg = improved.learner_config(arm)
        assert help_of(cfg) == "none" and cfg.network == "table" and not cfg.exploring_starts
    assert help_of(improved.learner_config("improved", **HELP["chart_q"])) == "chart_q"


def test_paper_task_is_the_marina_under_medium_wind_with_the_rule_and_a_large_collision_penalty():
    env = improved.paper_task()
    m = env.unwrapped.model
    assert m.port_map.name == world.bundled().name and m.rewards.collision == -50.0
    assert set(m.wind.levels) == {"medium"} and m.depth == 3


def _tiny(**kw):
    base = dict(total_steps=1_200, learning_starts=200, eval_every=400, n_envs=4, buffer_size=2_000)
    return improved.learner_config("improved", **{**base, **kw})


def test_train_runs_every_arm_and_stop_best_stops_at_the_first_that_counts():
    env = improved.paper_task(world.training_harbour())
    for arm in ("dqn", "ddqn_per"):
        t = improved.train(env, arm, [0, 1], config=dataclasses.replace(_tiny(), **improved.ARM_CHANGES[arm]),
                           progress=False)
        assert t.policies.shape == (2, env.unwrapped.model.n_states) and len(t.histories) == 2
    pbt = improved.improved_pbt(members=3, interval=50)
    t = improved.train(env, "improved", [5], config=_tiny(), pbt=pbt, progress=False)
    assert len(t.histories) == 3 and t.agent.pbt.seed == 5 and t.extra["schedule"][0][0] == 0
    with pytest.raises(ValueError, match="one population per call"):
        improved.train(env, "improved", [0, 1], config=_tiny(), pbt=pbt, progress=False)


def test_train_cached_trains_once_and_rescores_what_it_loads(tmp_path):
    env = improved.paper_task(world.training_harbour())
    cache = AgentCache(tmp_path)
    cfg = dataclasses.replace(_tiny(), **improved.ARM_CHANGES["ddqn"])
    first = improved.train_cached(env, "ddqn", [0], config=cfg, progress=False, cache=cache)
    assert first.agent is not None and len(list(tmp_path.glob("*.pt"))) == 1
    again = improved.train_cached(env, "ddqn", [0], config=cfg, progress=False, cache=cache)
    assert again.agent is None  # from the cache
    np.testing.assert_array_equal(again.policies, first.policies)
    # an entry whose policies no longer score what was stored is retrained, with a warning
    key = next(tmp_path.glob("*.pt")).stem
    entry = cache.load(key)
    cache.store(key, entry["policies"], [s + 0.5 for s in entry["scores"]], entry["histories"])
    with pytest.warns(UserWarning, match="training again"):
        third = improved.train_cached(env, "ddqn", [0], config=cfg, progress=False, cache=cache)
    assert third.agent is not None


def test_an_unwritable_cache_warns_and_still_trains(tmp_path):
    env = improved.paper_task(world.training_harbour())
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    cfg = dataclasses.replace(_tiny(total_steps=400), **improved.ARM_CHANGES["dqn"])
    with pytest.warns(UserWarning, match="not a folder"):
        t = improved.train_cached(env, "dqn", [0], config=cfg, progress=False, cache=AgentCache(blocker))
    assert t.agent is not None
