"""Population Based Training: truncation, exploit (copy) and explore (perturb) as in Fig. 3."""

import dataclasses

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, world
from portdock.learn.presets import book_config
from portdock.learn.optimizer import StackedAdam
from portdock.learn.pbt import PBT, PBTConfig, replay_schedule, truncation_selection


def test_truncation_never_lets_bottom_and_top_overlap():
    for n in (2, 3, 5, 7):
        bottom, top = truncation_selection(np.arange(n, dtype=float), 0.5)
        assert not set(bottom) & set(top) and len(bottom) == len(top) == n // 2
    with pytest.raises(ValueError, match="at least 2"):
        truncation_selection([1.0], 0.2)


def test_schedule_of_follows_the_lineage_backwards():
    pop = _population()
    pop.lr_history["lr"][0] = [1.0, 2.0, 3.0, 4.0, 5.0]  # initial rates, by member
    ev = lambda updates, member, donor, lr: {"updates": updates, "member": member, "donor": donor, "lr": lr}
    # member 0 copies member 1 at update 500; member 1 had copied member 2 at 300 and copies 4 at 1000
    pop.lineage = [ev(300, 1, 2, 3.3), ev(500, 0, 1, 3.5), ev(1000, 1, 4, 5.5)]
    assert pop.schedule_of(0) == [(0, 3.0), (300, 3.3), (500, 3.5)]  # 1's copy at 1000 is not 0's past
    assert pop.schedule_of(1) == [(0, 5.0), (1000, 5.5)]  # after its copy, its past is 4's
    assert pop.schedule_of(3) == [(0, 4.0)]


def test_truncation_picks_exactly_the_bottom_and_top_20_percent():
    evals = np.array([5.0, -1.0, 9.0, 3.0, 7.0, 0.0, 8.0, 2.0, 6.0, 4.0])
    bottom, top = truncation_selection(evals, 0.2)
    np.testing.assert_array_equal(bottom, [1, 5])   # the evals -1 and 0
    np.testing.assert_array_equal(top, [2, 6])      # the evals 9 and 8
    b3, t3 = truncation_selection(evals[:5], 0.2)   # 20 % of 5 is one member
    np.testing.assert_array_equal(b3, [1])
    np.testing.assert_array_equal(t3, [2])


def _population(members=5):
    env = PortDockingEnv(world.training_harbour(), wind="low")
    cfg = book_config(total_steps=1_200, learning_starts=200, eval_every=600, n_envs=4, hidden=(16,))
    return PBT(env, cfg, PBTConfig(members=members, interval=50, seed=3))


def test_exploit_copies_weights_optimizer_state_and_the_perturbed_rate_is_the_one_used():
    pop = _population()
    pop.agent.run(until=800, progress=False)
    lr_before = pop.agent.optimizer.lr.clone()
    evals = pop.member_evals()  # what the exploit step will rank by
    events = pop.exploit_and_explore()
    assert len(events) == 1  # 20 % of 5
    ev = events[0]
    b, d = ev["member"], ev["donor"]
    assert b == int(np.argmin(evals)) and d == int(np.argmax(evals))  # bottom and top 20 % of 5: one each
    assert ev["eval"] == evals[b] and ev["donor_eval"] == evals[d]
    for net in (pop.agent.online, pop.agent.target):
        for p in net.parameters():
            torch.testing.assert_close(p[b], p[d])
    opt = pop.agent.optimizer
    for t in opt.exp_avg + opt.exp_avg_sq:
        torch.testing.assert_close(t[b], t[d])
    assert 0.8 <= ev["factor"] <= 1.2
    assert float(opt.lr[b]) == pytest.approx(float(lr_before[d]) * ev["factor"], rel=1e-6)
    # the rate StackedAdam applies is the new one (the Ray Tune bug class): with the same
    # gradient and the same state, member b moves by exactly lr[b] / lr[d] times donor d's step
    params = opt.params
    before = [p.detach().clone() for p in params]
    for p in params:
        p.grad = torch.ones_like(p)
    opt.step()
    ratios = [((p[b] - q[b]).abs().sum() / (p[d] - q[d]).abs().sum()).item() for p, q in zip(params, before)]
    np.testing.assert_allclose(ratios, float(opt.lr[b] / opt.lr[d]), rtol=1e-4)


def test_population_is_seeded_and_records_its_lineage():
    a, b = _population(), _population()
    ha, hb = a.run(progress=False), b.run(progress=False)
    assert a.lineage == b.lineage and len(a.lineage) > 0
    assert [h["eval/score"] for h in ha] == [h["eval/score"] for h in hb]
    assert len(a.lr_history["lr"]) == len(a.lr_history["updates"])
    # the inherited schedule starts from some member's initial rate and ends at the current rate
    m = a.best_member()
    sched = a.schedule_of(m)
    assert sched[0][0] == 0
    assert sched[-1][1] == pytest.approx(float(a.agent.optimizer.lr[m]), rel=1e-6)


def test_bad_population_settings_raise():
    with pytest.raises(ValueError, match="2 to 80"):
        PBTConfig(members=1)
    with pytest.raises(ValueError, match="truncation"):
        PBTConfig(truncation=0.7)
    for field, value in [("eval_episodes", 0), ("lr_range", (0.0, 1e-2)), ("lr_range", (1e-2, 1e-4)),
                         ("perturb", (-1.0, 0.5))]:
        with pytest.raises(ValueError, match=field):
            PBTConfig(**{field: value})


def test_replay_schedule_sets_the_scheduled_rate_at_every_update(monkeypatch):
    env = PortDockingEnv(world.training_harbour(), wind="low")
    cfg = book_config(total_steps=1_200, learning_starts=200, eval_every=200, n_envs=4, hidden=(16,))
    schedule = [(0, 1e-3), (60, 4e-4), (150, 2e-3)]
    seen = []  # the rates of every learner at each optimizer step; step k is update k
    step = StackedAdam.step

    def spy(self):
        seen.append(self.lr.tolist())
        step(self)

    monkeypatch.setattr(StackedAdam, "step", spy)
    agent, histories = replay_schedule(env, cfg, schedule, seeds=[0, 1])
    assert len(histories) == 2 and agent.updates == len(seen) == 2 * (1_200 - 200) // 4 + 2
    # the rate is set after every iteration (updates_per_iteration updates) from the count
    # reached, so update u sees the schedule at the count of the last iteration's end
    for u, lrs in enumerate(seen):
        done = u - u % cfg.updates_per_iteration
        want = 1e-3 if done < 60 else 4e-4 if done < 150 else 2e-3
        assert lrs == pytest.approx([want, want], rel=1e-6)
    assert histories[0]["charts/learning_rate"][-1] == pytest.approx(2e-3, rel=1e-6)
    with pytest.raises(ValueError, match="starts at update 0"):
        replay_schedule(env, cfg, [(10, 1e-3)])


def test_exact_ranking_ranks_by_the_greedy_policies_exact_scores():
    pop = _population()
    pop.agent.run(until=800, progress=False)
    exact = PBT(pop.agent.env, pop.agent.config, dataclasses.replace(pop.pbt, ranking="exact"))
    exact.agent = pop.agent  # the same trained members, ranked the other way
    scores = exact.member_evals()
    worst, best = int(np.argmin(scores)), int(np.argmax(scores))
    assert scores[best] > scores[worst]
    with torch.no_grad():  # give the worst member the best one's weights: it must rank level with it
        for p in pop.agent.online.parameters():
            p[worst] = p[best]
    after = exact.member_evals()
    assert after[worst] == pytest.approx(scores[best]) and np.delete(after, worst) == pytest.approx(np.delete(scores, worst))
    assert exact.exploit_and_explore() and exact.eval_history["score"][-1] == pytest.approx(after)
    with pytest.raises(ValueError, match="ranking"):
        PBTConfig(ranking="loss")


def test_late_moments_take_pbt_scores_before_copies_and_grid_evaluations_after():
    from types import SimpleNamespace

    from portdock.learn.pbt import late_moments

    h = lambda scores, flags: {"eval/updates": [100, 202, 302, 402], "eval/score": scores,
                               "eval/near_optimal": flags}
    grid = SimpleNamespace(histories=[
        h([[0.1, 0.2], [0.5, 0.3], [0.9, 0.8], [0.7, 1.0]], [False, False, True, False]),
        h([[1.0, 1.0], [0.0, 1.0], [1.0, 0.99], [0.98, 0.99]], [True, False, True, True])])
    scores, flags = late_moments(grid, [200, 300])  # first evaluations at or after: 202 and 302
    np.testing.assert_allclose(scores, [[0.3, 0.8, 0.7], [0.0, 0.99, 0.98]])
    np.testing.assert_array_equal(flags, [[False, True, False], [False, True, True]])

    pop = _population(members=2)
    pop.agent.histories = grid.histories  # the end of training: the last evaluation
    pop.eval_history = {"updates": [200, 300], "eval": [[0, 0], [0, 0]], "score": [[0.4, 0.6], [0.2, 0.9]],
                        "near_optimal": [[False, True], [False, True]]}
    scores, flags = late_moments(pop, [300])
    np.testing.assert_allclose(scores, [[0.2, 0.7], [0.9, 0.98]])  # recorded before the copy at 300
    np.testing.assert_array_equal(flags, [[False, False], [True, True]])


def test_a_saved_population_continues_exactly(tmp_path):
    straight = _population()
    straight.run(until=1_200, progress=False)
    first = _population()
    first.run(until=600, progress=False, checkpoint_path=tmp_path / "pbt.pt")
    resumed = PBT.load(tmp_path / "pbt.pt", first.agent.env)
    assert resumed.agent.step == 600 and resumed.pbt == first.pbt
    resumed.run(until=1_200, progress=False)
    assert resumed.lineage == straight.lineage and resumed.lr_history == straight.lr_history
    strip = lambda h: {k: v for k, v in h.items() if k not in ("eval/seconds", "charts/SPS")}
    assert [strip(h) for h in resumed.histories] == [strip(h) for h in straight.histories]


def test_stop_ends_a_population_early_right_after_an_evaluation():
    pop = _population()
    asked = []

    def stop(p):
        asked.append((p.step, p.histories[0]["eval/step"][-1]))
        return p.step >= 400

    pop.run(until=1_200, progress=False, stop=stop)
    every = pop.agent.config.eval_every
    first = -(-400 // every) * every  # the first evaluation at or after step 400
    assert first < 1_200 and pop.agent.step == first
    assert all(step == evaluated for step, evaluated in asked)  # asked only with the weights just scored
    assert [s for s, _ in asked] == list(range(every, first + 1, every))
