"""portdock.learn.learner: one protocol for every learner, no import circles in learn/, chapter 2 without torch."""

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from portdock import PortDockingEnv, world
from portdock.learn.learner import Learner

LEARN = Path(__file__).resolve().parent.parent / "portdock" / "learn"

#: what every learner offers (each writes its own collect and learn)
PROTOCOL = ("run", "evaluate", "score_policies", "histories", "greedy_policies", "collect", "learn")


def learn_imports() -> dict:
    """``{module: {modules of portdock.learn it imports}}``, module-level and inside functions alike."""
    graph = {}
    for path in LEARN.glob("*.py"):
        name = path.stem
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:  # from .x import y / from . import x
                if node.module:
                    edges.add(node.module.split(".")[0])
                else:
                    edges.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("portdock.learn."):
                edges.add(node.module.split(".")[2])
            elif isinstance(node, ast.Import):
                edges.update(a.name.split(".")[2] for a in node.names if a.name.startswith("portdock.learn."))
        graph[name] = {e for e in edges if (LEARN / f"{e}.py").exists() and e != name}
    return graph


def cycles(graph: dict) -> list:
    """Every strongly connected set of more than one module (Tarjan), sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circles_in_learn():
    graph = learn_imports()
    assert {"dqn", "loop", "qlearner", "qlearning", "learner", "pbt"} <= set(graph)
    assert cycles(graph) == []
    assert graph["loop"] & {"dqn", "qlearner", "pbt", "learner"} == set()  # the loop imports no learner


def test_chapter_2_needs_no_torch():
    """What chapter 2 imports (its setup cell), in a fresh interpreter: torch never loads."""
    code = ("import sys\n"
            "from portdock import PortDockingEnv, exact, plotting, stats\n"
            "from portdock.exact.evaluation import Scorer, greedy_policy, NEAR_OPTIMAL_SCORE\n"
            "from portdock.learn.qlearner import QLearner, train_q_learning\n"
            "from portdock.learn.qlearning import QLearningConfig, td_update\n"
            "from portdock.learn.starts import exploring_start_states\n"
            "from portdock import world\n"
            "env = PortDockingEnv(world.training_harbour(), wind='low')\n"
            "cfg = QLearningConfig(n_envs=4, total_steps=800, eval_every=400)\n"
            "q, h = train_q_learning(env, cfg, seed=0, progress=False)\n"
            "assert len(h['eval/step']) == 2\n"
            "print('torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"


@pytest.fixture(scope="module")
def learners():
    from portdock.learn.dqn import DQN
    from portdock.learn.pbt import PBT, PBTConfig
    from portdock.learn.presets import book_config
    from portdock.learn.qlearner import QLearner
    from portdock.learn.qlearning import QLearningConfig

    env = PortDockingEnv(world.training_harbour(), wind="low")
    cfg = book_config(total_steps=400, learning_starts=100, eval_every=200, n_envs=4, hidden=(8,))
    return {"q": QLearner(env, QLearningConfig(n_envs=4, total_steps=800, eval_every=400)),
            "dqn": DQN(env, cfg, seeds=[0, 1]),
            "pbt": PBT(env, cfg, PBTConfig(members=2, interval=20, seed=1))}


def test_every_learner_satisfies_the_protocol(learners):
    for name, learner in learners.items():
        assert isinstance(learner, Learner), name
        for attr in PROTOCOL:
            assert hasattr(learner, attr), (name, attr)
        histories = learner.run(progress=False)
        assert histories is learner.histories and len(histories) == learner.members
        assert len(histories[0]["eval/step"]) == 2, name  # every eval_every and at the budget
        policies = learner.greedy_policies()
        assert policies.shape == (learner.members, learner.action_values().shape[1])
        scores = learner.score_policies(policies)
        assert [s.score.tolist() for s in scores] == [h["eval/score"][-1] for h in histories], name


def test_a_population_is_its_members_learner(learners):
    pop = learners["pbt"]
    assert pop.histories is pop.agent.histories and pop.step == pop.agent.step and pop.updates == pop.agent.updates
    np.testing.assert_array_equal(pop.greedy_policies(), pop.agent.greedy_policies())
    assert pop.eval_history["updates"]  # learn() ran PBT rounds: exploit and explore happened
