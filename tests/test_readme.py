"""The README's results table is the one tools/readme_results.py makes from the results files, and its example runs."""

import importlib.util
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tool():
    spec = importlib.util.spec_from_file_location("readme_results", ROOT / "tools" / "readme_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readmes_results_table_is_the_one_the_results_files_give():
    tool = _tool()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    start, end = readme.index(tool.BEGIN), readme.index(tool.END) + len(tool.END)
    assert readme[start:end] == tool.table(), "run `python tools/readme_results.py --write`"


def test_the_table_reads_the_known_counts_of_a_results_file():
    tool = _tool()
    rows = tool.rows()
    ports = [r for r in rows if r[4] == "`results/unseen_ports.json`"]
    data = json.loads((ROOT / "results" / "unseen_ports.json").read_text())["ports"].values()
    helps = tool._help({p.get("help") for p in data})
    which = f"{len(data)} generated ports" + ("" if len(data) == 20 else " (of 20; resume to run the rest)")
    assert ports == [(f"{which}, CLI defaults, {helps}", "improved learner",
                      f"{sum(p['reached'] for p in data)} of {len(data)} ports", "-", "`results/unseen_ports.json`")]
    assert {r[4] for r in rows} >= {f"`results/{n}.json`" for n in ("paper_experiment", "help_chart_q", "eq7")}
    for name in ("paper_experiment", "help_chart_q"):  # every row names its help; the improved learner per population
        main = json.loads((ROOT / "results" / f"{name}.json").read_text())
        pops, file_rows = main["spec"]["populations"], [r for r in rows if r[4] == f"`results/{name}.json`"]
        assert file_rows and all("help `" in r[0] for r in file_rows)
        improved = [r for r in file_rows if r[1] == "improved"]
        assert len(improved) == 1 and improved[0][2].endswith(f" of {pops} populations (first member)")  # never pooled
    assert "help `none`: reward alone" in [r for r in rows if r[4] == "`results/paper_experiment.json`"][0][0]
    assert "help `chart_q`" in [r for r in rows if r[4] == "`results/help_chart_q.json`"][0][0]
    text = f"before\n{tool.BEGIN}\nold\n{tool.END}\nafter"
    assert tool.replace(text, "NEW") == "before\nNEW\nafter"


def test_the_table_names_each_files_command_and_machine():
    tool = _tool()
    table = tool.table()
    for name in [n for n, _, _ in tool.EXPERIMENTS] + tool.OTHERS:
        prov = json.loads((ROOT / "results" / f"{name}.json").read_text())["provenance"]
        line = next(line for line in table.splitlines() if line.startswith(f"- `results/{name}.json`: "))
        assert f"`{prov['command']}`" in line and f"{prov['machine']['cores']} cores" in line


def test_the_tool_reads_another_folder_but_writes_only_from_results(tmp_path, capsys):
    tool = _tool()
    assert tool.main(["--results", str(tmp_path / "nope")]) == 2
    assert tool.main(["--write", "--results", str(tmp_path)]) == 2
    assert "results/ only" in capsys.readouterr().err


def test_the_readme_is_short_and_its_package_example_runs(capsys):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 120
    example = re.search(r"## The package\n\n```python\n(.*?)```", readme, re.S).group(1)
    exec(compile(example, "README.md", "exec"), {})
    printed = capsys.readouterr().out
    import gymnasium as gym
    from portdock import exact

    env = gym.make("portdock/PortDocking-v0", wind="medium")
    _, policy = exact.value_iteration(env, gamma=0.99)
    returns = exact.evaluate_policy(env, policy, gamma=1.0)
    assert printed == f"{returns}\n" and len(returns) == len(env.unwrapped.port_map.starts)  # one per start


def test_the_readmes_module_table_names_functions_that_exist():
    import importlib

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for path, names in re.findall(r"\| `(portdock/[\w/]+)\.py` \| (.*?) \|", readme):
        module = importlib.import_module(path.replace("/", "."))
        owner = None
        for name in re.findall(r"`([\w.]+)`", names):
            if name.startswith("."):
                name = f"{owner}{name}"
            obj = module
            for part in name.split("."):
                obj = getattr(obj, part)
            owner = name.split(".")[0]
        assert owner, path


def test_steps_are_written_in_thousands_and_an_interval_without_a_lower_end_as_not_reached():
    from types import SimpleNamespace as CI

    steps = _tool()._steps
    assert steps(CI(value=178_000.0, low=115_000.0, high=float("inf"))) == "178 k [115 k, n.r.]"
    assert steps(CI(value=float("inf"), low=145_400.0, high=float("inf"))) == "n.r. [145 k, n.r.]"
    assert steps(CI(value=float("inf"), low=float("inf"), high=float("inf"))) == "not reached"
