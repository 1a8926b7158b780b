"""PBT on Ray Tune (portdock.pbt_ray): the in-process record, the applied rate, crashes and resumes.

The first tests need no Ray: the package never imports it, and bad settings or a missing
Ray are refused with one line before anything runs. The others are skipped without Ray
(``pip install -e '.[ray]'``); CI runs them in their own venv on a local 2-CPU instance.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from portdock import PortDockingEnv, world, pbt_ray
from portdock.learn.presets import book_config
from portdock.learn.pbt import PBT, PBTConfig, late_moments, replay_schedule, truncation_selection

pbt_ray.use_loopback()  # before Ray is imported: the local instance stays on 127.0.0.1
ROOT = Path(__file__).resolve().parents[1]
TINY = dict(total_steps=1_000, learning_starts=200, eval_every=200, n_envs=4, hidden=(16,))
POP = PBTConfig(members=4, truncation=0.25, interval=100, seed=3)  # 25 % of 4: one bottom, one top member


def _env():
    return PortDockingEnv(world.training_harbour(), wind="low")


def test_the_package_never_imports_ray():
    code = "import sys, portdock, portdock.learn.pbt, portdock.pbt_ray, portdock.learn.dqn; print('ray' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"


def test_without_ray_the_backend_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    monkeypatch.setitem(sys.modules, "ray.tune", None)
    with pytest.raises(ImportError) as err:
        pbt_ray.run(_env(), book_config(**TINY), POP, storage="unused")
    message = str(err.value)
    assert "\n" not in message and "not installed" in message and "pip install -e '.[ray]'" in message


@pytest.mark.parametrize("args, says", [([], "not installed: pip install -e '.[ray]'"),
                                        (["--members", "4"], "a population of 4 has no bottom or top 20%")])
def test_the_benchmark_command_refuses_in_one_line_before_anything_runs(tmp_path, args, says):
    code = ("import runpy, sys; sys.modules['ray'] = None; sys.argv = ['pbt_ray.py', *sys.argv[1:]]; "
            "runpy.run_path('benchmarks/pbt_ray.py', run_name='__main__')")
    out = subprocess.run([sys.executable, "-c", code, *args, "--out", str(tmp_path / "r.json")], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and says in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not (tmp_path / "r.json").exists()


def test_bad_populations_and_addresses_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match="a population of 4 has no bottom or top 20%.*at least 5 members"):
        pbt_ray.check_settings(PBTConfig(members=4))
    if _has_ray():
        pbt_ray.check_settings(PBTConfig(members=5))  # 20 % of 5 is one member
    else:
        with pytest.raises(ImportError, match="not installed"):
            pbt_ray.check_settings(PBTConfig(members=5))
    with pytest.raises(ValueError, match="perturb must be a pair"):
        PBTConfig(perturb=(0.0, 1.2))  # a factor range that is not positive
    for address in ("127.0.0.1:1", "ray://127.0.0.1:1", "no-port-given"):
        with pytest.raises(ConnectionError, match="cannot reach a Ray cluster at") as err:
            pbt_ray.check_settings(POP, address)
        assert "\n" not in str(err.value)
    assert not list(tmp_path.iterdir())


def test_initial_rates_are_the_in_process_draw():
    pop = PBT(_env(), book_config(**TINY), POP)
    np.testing.assert_array_equal(pbt_ray.initial_rates(POP), pop.lr_history["lr"][0])


def test_perturbation_is_uniform_in_the_range_not_rays_two_factors():
    perturb = pbt_ray.PerturbLearningRate((0.8, 1.2), seed=0)
    factors = np.array([perturb({"lr": 1.0})["factor"] for _ in range(2_000)])
    assert factors.min() >= 0.8 and factors.max() <= 1.2
    counts, _ = np.histogram(factors, bins=4, range=(0.8, 1.2))
    assert counts.min() > 400  # every quarter of the range is hit (Ray's default would hit only 0.8 and 1.2)
    out = perturb({"lr": 2e-3, "member": 1})
    assert out["member"] == 1 and out["lr"] == pytest.approx(2e-3 * out["factor"], rel=1e-12)


def test_record_drops_reports_undone_by_a_restore():
    r = lambda u: {"updates": u}
    assert pbt_ray.without_rollbacks([r(50), r(100), r(150), r(100), r(150), r(200)]) == [r(50), r(100), r(150), r(200)]


def test_a_local_ray_instance_is_kept_on_loopback():
    code = ("import os, sys; os.environ.pop('RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER', None); import portdock.pbt_ray as p; "
            "print(p.use_loopback()['_node_ip_address'], os.environ['RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER'], 'ray' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["127.0.0.1", "0", "False"]


def _has_ray():
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


# -- with Ray ------------------------------------------------------------------------------


def _member(config, env):
    m = pbt_ray.member_class()(config=config)
    m.env = env
    return m


def _config(member, lr, **extra):
    return {"member": member, "seed": 3000 + member, "lr": lr, "dqn": book_config(**TINY).to_json(),
            "interval": POP.interval, "eval_episodes": 10, **extra}


@pytest.mark.parametrize("reused", [False, True])
def test_after_an_exploit_the_optimizer_applies_the_perturbed_rate(tmp_path, monkeypatch, reused):
    """The bug class of Ray #62173: a restored optimizer must not keep the donor's rate."""
    pytest.importorskip("ray.tune")
    monkeypatch.setattr("ray.tune.trainable.trainable.DEFAULT_STORAGE_PATH", str(tmp_path))  # its log folder
    env = _env()
    donor = _member(_config(0, 1e-3), env)
    for _ in range(3):
        donor.step()
    saved = tmp_path / "checkpoint"
    saved.mkdir()
    donor.save_checkpoint(str(saved))
    member = _member(_config(1, 5e-3), env)
    member.step()
    new = _config(1, 1e-3 * 1.1, factor=1.1, donor=0)
    if reused:  # Tune's reuse of the member's actor: reset_config, then restore
        member.config = new
        assert member.reset_config(new)
    else:  # a fresh actor for the member
        member = _member(new, env)
    member.load_checkpoint(str(saved))
    a, b = donor.agent, member.agent
    for x, y in [(a.online, b.online), (a.target, b.target)]:
        for p, q in zip(x.parameters(), y.parameters()):
            torch.testing.assert_close(p, q, rtol=0, atol=0)
    for p, q in zip(a.optimizer.exp_avg + a.optimizer.exp_avg_sq, b.optimizer.exp_avg + b.optimizer.exp_avg_sq):
        torch.testing.assert_close(p, q, rtol=0, atol=0)
    np.testing.assert_array_equal(a.replay.state_dict()["obs"], b.replay.state_dict()["obs"])
    assert member.copied == {"donor": 0, "updates": a.updates, "step": a.step, "factor": 1.1, "lr": 1.1e-3,
                             "donor_eval": pytest.approx(np.mean(a.histories[0]["charts/episodic_return"][-10:]))}
    assert b.rngs[0].bit_generator.state != a.rngs[0].bit_generator.state  # its own random streams
    # the same gradient from the same state: the member moves by exactly 1.1 times the donor's step
    before = [(p.detach().clone(), q.detach().clone()) for p, q in zip(a.optimizer.params, b.optimizer.params)]
    for opt in (a.optimizer, b.optimizer):
        for p in opt.params:
            p.grad.copy_(torch.ones_like(p))
        opt.step()
    ratios = [((q - q0).abs().sum() / (p - p0).abs().sum()).item()
              for (p0, q0), p, q in zip(before, a.optimizer.params, b.optimizer.params)]
    np.testing.assert_allclose(ratios, 1.1, rtol=1e-4)
    result = member.step()  # and a Tune step keeps it
    assert result["lr"] == pytest.approx(1.1e-3, rel=1e-6) and result["copied"]["donor"] == 0


def _killing_member(marker: str, victim: int, at_updates: int):
    """A member class whose ``victim`` kills its own worker once, mid-step, past ``at_updates``."""
    Member = pbt_ray.member_class()

    class Crashing(Member):
        def step(self):
            if self.config["member"] == victim and self.agent is not None and self.agent.updates >= at_updates \
                    and not os.path.exists(marker):
                Path(marker).write_text("killed")
                os.kill(os.getpid(), signal.SIGKILL)  # the worker dies as a killed node's would
            return super().step()

    return Crashing


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, logging_level="warning", log_to_driver=False,
             runtime_env={"env_vars": {"OMP_NUM_THREADS": "1"}}, **pbt_ray.LOOPBACK)
    assert {n["NodeManagerAddress"] for n in ray.nodes()} == {"127.0.0.1"}  # nothing listens off loopback
    yield ray
    ray.shutdown()


def test_a_ray_population_keeps_the_in_process_record_and_survives_a_killed_worker(ray_local, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    env, config = _env(), book_config(**TINY)
    marker = str(tmp_path / "killed")
    crashing = _killing_member(marker, victim=1, at_updates=2 * POP.interval)
    rec = pbt_ray.run(env, config, POP, storage=tmp_path, name="pop", progress=False, trainable=crashing)
    assert os.path.exists(marker)  # the worker was killed once ...
    # ... and the population finished with every round of every member: the same rounds and
    # updates as the in-process engine on this config
    pop = PBT(env, config, POP)
    pop.run(progress=False)
    assert rec.eval_history["updates"] == pop.eval_history["updates"] and rec.agent.updates == pop.agent.updates
    assert [len(h["eval/score"]) for h in rec.histories] == [len(h["eval/score"]) for h in pop.histories]
    assert rec.lr_history["lr"][0] == pop.lr_history["lr"][0]
    # one copy per round (25 % of 4), bottom to top by the ranked Eval, with the recorded rates
    rounds = rec.eval_history["updates"]
    assert sorted(ev["updates"] for ev in rec.lineage) == rounds
    for ev in rec.lineage:
        k = rounds.index(ev["updates"])
        bottom, top = truncation_selection(rec.eval_history["eval"][k], POP.truncation)  # ties: as in-process
        assert [ev["member"]] == bottom.tolist() and [ev["donor"]] == top.tolist()
        assert 0.8 <= ev["factor"] <= 1.2
        donor_rate = rec.lr_history["lr"][k][ev["donor"]]  # the donor's rate in the interval before the copy
        assert ev["lr"] == pytest.approx(donor_rate * ev["factor"], rel=1e-12)
        assert rec.lr_history["lr"][k + 1][ev["member"]] == ev["lr"]
        # the rate the member's optimizer read in the next interval is the perturbed one
        nxt = next(r for r in rec.reports[ev["member"]] if r["updates"] > ev["updates"])
        assert nxt["lr"] == pytest.approx(ev["lr"], rel=1e-6) and nxt["copied"]["donor"] == ev["donor"]
    changed = {(k, m) for k in range(len(rounds)) for m in range(POP.members)
               if rec.lr_history["lr"][k + 1][m] != rec.lr_history["lr"][k][m]}
    assert changed == {(rounds.index(ev["updates"]), ev["member"]) for ev in rec.lineage}
    # chapter 7's tools work on the record unchanged
    best = rec.best_member()
    schedule = rec.schedule_of(best)
    assert schedule[0][0] == 0 and schedule[-1][1] == pytest.approx(rec.reports[best][-1]["lr"], rel=1e-6)
    scores, flags = late_moments(rec, rounds[-2:])
    assert scores.shape == flags.shape == (POP.members, 3)
    agent, _ = replay_schedule(env, config, schedule, seeds=[7])  # the found schedule trains fresh learners
    assert float(agent.optimizer.lr[0]) == pytest.approx(schedule[-1][1], rel=1e-6)
    again = pbt_ray.RayPBT.from_json(rec.to_json())
    assert again.lineage == rec.lineage and again.lr_history == rec.lr_history
    # the finished population, asked for again, is read back; another population may not reuse its folder
    same = pbt_ray.run(env, config, POP, storage=tmp_path, name="pop", progress=False, trainable=crashing)
    assert same.lineage == rec.lineage and same.eval_history == rec.eval_history
    with pytest.raises(ValueError, match="holds another population"):
        pbt_ray.run(env, book_config(**{**TINY, "total_steps": 2_000}), POP, storage=tmp_path, name="pop")


DRIVER = """
import sys
from portdock import PortDockingEnv, pbt_ray, world
from portdock.learn.presets import book_config
from portdock.learn.pbt import PBTConfig
env = PortDockingEnv(world.training_harbour(), wind="low")
rec = pbt_ray.run(env, book_config(**{longer!r}), PBTConfig(members=4, truncation=0.25, interval=100, seed=3),
                  storage=sys.argv[1], name="pop", num_cpus=2, progress=False)
open(sys.argv[1] + "/record.json", "w").write(rec.to_json())
print("ROUNDS", rec.eval_history["updates"], "COPIES", len(rec.lineage))
"""


def test_a_killed_driver_resumes_from_rays_checkpoints(tmp_path):
    pytest.importorskip("ray.tune")
    script = tmp_path / "driver.py"
    longer = {**TINY, "total_steps": 1_800}  # seven rounds
    script.write_text(textwrap.dedent(DRIVER.format(longer=longer)))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    reports = tmp_path / "pop" / "reports.jsonl"
    first = subprocess.Popen([sys.executable, str(script), str(tmp_path)], cwd=ROOT, env=env,
                             start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    deadline = time.time() + 120
    while time.time() < deadline and (not reports.exists() or len(reports.read_text().splitlines()) < 8):
        time.sleep(0.2)  # two rounds of four members reported
    time.sleep(2.5)  # one period of Tune's experiment state (which checkpoint is each member's latest)
    assert first.poll() is None, first.stdout.read().decode()[-2000:]
    os.killpg(first.pid, signal.SIGKILL)  # the driver and the local Ray it started
    first.wait()
    before = reports.read_text().splitlines()
    assert 8 <= len(before) < 32
    second = subprocess.run([sys.executable, str(script), str(tmp_path)], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=240)
    assert second.returncode == 0, second.stdout[-2000:] + second.stderr[-2000:]
    after = reports.read_text().splitlines()
    assert after[:len(before)] == before  # nothing reported before the kill is lost
    resumed = [json.loads(line) for line in after[len(before):]]
    assert resumed and min(r["updates"] for r in resumed) > POP.interval  # resumed from checkpoints, not from 0
    rec = pbt_ray.RayPBT.from_json((tmp_path / "record.json").read_text())
    assert all(rs[-1]["done"] for rs in rec.reports.values())
    pop = PBT(_env(), book_config(**longer), POP)
    pop.run(progress=False)
    rounds = rec.eval_history["updates"]
    assert rounds == pop.eval_history["updates"] and sorted(ev["updates"] for ev in rec.lineage) == rounds
    changed = {(k, m) for k in range(len(rounds)) for m in range(POP.members)  # every change of rate is a copy
               if rec.lr_history["lr"][k + 1][m] != rec.lr_history["lr"][k][m]}
    assert changed == {(rounds.index(ev["updates"]), ev["member"]) for ev in rec.lineage}
    for m, rs in rec.reports.items():  # and the rate each member's optimizer read is the recorded one
        for r in rs:
            k = int(np.searchsorted(rounds, r["updates"], side="left"))  # the interval this report closes
            assert r["lr"] == pytest.approx(rec.lr_history["lr"][k][m], rel=1e-6)
    assert f"ROUNDS {rec.eval_history['updates']}" in second.stdout


# -- the results files the chapter reads (no Ray needed) -------------------------------------


@pytest.mark.parametrize("name", ["pbt_ray.json", "pbt_ray_marina.json"])
def test_the_results_files_match_the_code_and_their_records(name):
    results = pbt_ray.load_results(ROOT / "results" / name)  # refuses results of other learning code
    assert results["provenance"]["command"].startswith("python benchmarks/pbt_ray.py")
    for row in results["populations"]:
        rec = pbt_ray.RayPBT.from_json(json.dumps(row["ray"]["record"]))
        assert len(rec.lineage) == row["ray"]["copies"] and rec.agent.updates == row["ray"]["updates"]
        scores, _ = late_moments(rec, rec.eval_history["updates"][-4:])  # the late scores it states
        np.testing.assert_allclose(np.median(scores, axis=1), row["ray"]["late"], rtol=0, atol=0)
        assert len(rec.eval_history["updates"]) == len(rec.lr_history["updates"]) - 1 == len(set(
            ev["updates"] for ev in rec.lineage))
        if "in_process" in row:
            assert row["in_process"]["updates"] == row["ray"]["updates"]


def test_a_missing_or_corrupt_results_file_is_one_clear_line(tmp_path):
    with pytest.raises(ValueError, match="no results file at pbt_ray.json: run `python benchmarks/pbt_ray.py`"):
        pbt_ray.load_results(tmp_path / "pbt_ray.json")
    (tmp_path / "pbt_ray_marina.json").write_text('{"provenance": ')
    with pytest.raises(ValueError, match="not a readable results file.*--task marina"):
        pbt_ray.load_results(tmp_path / "pbt_ray_marina.json")
    (tmp_path / "pbt_ray.json").write_text(json.dumps({"provenance": {"source_hash": "0" * 16},
                                                       "populations": [{"ray": {}}]}))
    with pytest.raises(ValueError, match="made by other learning code"):
        pbt_ray.load_results(tmp_path / "pbt_ray.json")
