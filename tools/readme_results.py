"""The README's results-at-a-glance table, generated from the results files in ``results/``.

Every figure in it is read from a results file through the readers the book uses
(:func:`portdock.results.load_results` and :func:`portdock.results.summarize` for the
experiment's files, :func:`portdock.pbt_ray.load_results` for the Ray file), and every row
names the help its learners got (:func:`portdock.learn.config.help_of` of the recorded
configs); below the table, each file's command, commit and machine::

    python tools/readme_results.py                       # print the table
    python tools/readme_results.py --results /tmp/copy   # print it from another folder's files
    python tools/readme_results.py --write               # put it into README.md, between its markers

``tests/test_readme.py`` fails when the README's table differs from what this prints, so
after a results file is recomputed, run it with ``--write`` (which reads ``results/`` only).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "results"
BEGIN, END = "<!-- results table: python tools/readme_results.py --write -->", "<!-- end of results table -->"

#: The experiment files of the table: (file name, what its rows are, the one arm shown or None for all).
EXPERIMENTS = [("paper_experiment", "Fig. 3", None),
               ("help_chart_q", "Fig. 3", None),
               ("eq7", "eq. (7)'s ε", "ddqn_per")]
#: The other files: the unseen ports and PBT on Ray.
OTHERS = ["unseen_ports", "pbt_ray"]


def _steps(ci) -> str:
    """``median [low, high]`` of a bootstrap interval of env steps, in thousands."""
    def k(v):
        return "n.r." if not np.isfinite(v) else f"{v / 1000:.0f} k"
    if not np.isfinite(ci.low):
        return "not reached"
    return f"{k(ci.value)} [{k(ci.low)}, {k(ci.high)}]"


#: The help conditions (:data:`portdock.learn.config.HELP`) in a few words, for the table's rows.
SHORT = {"none": "reward alone", "distance": "the map's distances", "chart": "the chart's values",
         "chart_q": "residual on the windless plan"}


def _help(helps) -> str:
    """``help `none`: reward alone`` for the conditions ``helps`` (None: not recorded)."""
    return " and ".join(f"help `{h}`: {SHORT[h]}" if h in SHORT else "help not recorded"
                        for h in sorted(helps, key=str))


def helps_of_file(data: dict) -> set:
    """The help conditions of a results file's learners: from the configs, or each port's record."""
    from portdock.learn.config import help_of

    if "configs" in data:
        return {help_of(SimpleNamespace(**c)) for c in data["configs"].values()}
    return {p.get("help") for p in data.get("ports", {}).values()}


def rows(folder: Path = RESULTS) -> list[tuple[str, str, str, str, str]]:
    """``(experiment, learner, near-optimal, median env steps [95 % CI], file)`` per row of the table."""
    from portdock import results, stats
    from portdock.pbt_ray import load_results as load_ray

    out = []
    for name, what, only in EXPERIMENTS:
        data = results.load_results(folder / f"{name}.json", check_source=False)
        label = f"{what}, {_help(helps_of_file(data))}, {data['spec']['budget'] / 1000:.0f} k steps"
        for arm, s in results.summarize(data).items():
            if only in (None, arm):
                runs, steps = f"{s['reached']} of {s['runs']}", _steps(s["median_steps"])
                if arm == "improved":  # PBT members copy each other: the unit is the population
                    first = np.array([stats.population_summary(u["histories"]).first_steps
                                      for u in data["units"].values() if u["arm"] == arm])
                    runs = f"{int(np.isfinite(first).sum())} of {first.size} populations (first member)"
                    steps = _steps(stats.median_ci(first))
                out.append((label, s["label"], runs, steps, f"`results/{name}.json`"))
    unseen = json.loads((folder / "unseen_ports.json").read_text())
    ports = unseen["ports"].values()
    planned = 20  # benchmarks/unseen_ports.py's default --ports
    which = f"{len(ports)} generated ports" + (f" (of {planned}; resume to run the rest)" if len(ports) < planned else "")
    out.append((f"{which}, CLI defaults, {_help(helps_of_file(unseen))}",
                "improved learner", f"{sum(p['reached'] for p in ports)} of {len(ports)} ports", "-",
                "`results/unseen_ports.json`"))
    ray = load_ray(folder / "pbt_ray.json", check_source=False)["populations"]
    ratio = np.median([p["ray"]["seconds"] / p["in_process"]["seconds"] for p in ray])
    out.append(("PBT on Ray Tune against in-process", f"{len(ray)} populations", f"Ray {ratio:.1f}x slower",
                "-", "`results/pbt_ray.json`"))
    return out


def _made(name: str, prov: dict, data: dict) -> str:
    """One line: the file, the command that made it, the commit, the machine and the minutes."""
    m = prov.get("machine", {})
    seconds = prov.get("seconds") or sum(p.get("seconds", 0) for p in data.get("ports", {}).values())
    return (f"- `results/{name}.json`: `{prov.get('command')}`, commit {(prov.get('commit') or 'unknown')[:7]}, "
            f"on {m.get('cpu')} ({m.get('cores')} cores, {m.get('arch')}), {float(seconds) / 60:.0f} min")


def table(folder: Path = RESULTS) -> str:
    """The Markdown table, with each file's command, commit and machine, between the README's markers."""
    from portdock.provenance import source_hash

    lines = ["| experiment | learner | near-optimal | median env steps [95 % CI] | file |",
             "| --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows(folder)]
    names = [name for name, _, _ in EXPERIMENTS] + OTHERS
    files = {name: json.loads((folder / f"{name}.json").read_text()) for name in names}
    lines += [""] + [_made(name, data["provenance"], data) for name, data in files.items()]
    from portdock.learn.config import HELP_LABELS

    found = set().union(*(helps_of_file(d) for d in files.values()))
    helps = [h for h in HELP_LABELS if h in found]  # in HELP's order: none first
    learning = [d["provenance"] for n, d in files.items() if n != "pbt_ray"]  # the Ray file hashes its own code
    current = sum(p.get("source_hash") == source_hash() for p in learning)
    stale = "" if current == len(learning) else " (the book refuses the others until they are computed again)"
    lines += ["", "Help: " + "; ".join(f"`{h}`, {HELP_LABELS[h]}" for h in helps)
              + f". {current} of the {len(learning)} experiment files were computed by the current learning "
                f"code{stale}."]
    return "\n".join([BEGIN, *lines, END])


def replace(text: str, new: str) -> str:
    """``text`` with the part between the markers (included) replaced by ``new``."""
    start, end = text.index(BEGIN), text.index(END) + len(END)
    return text[:start] + new + text[end:]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="write the table into README.md (from results/ only)")
    p.add_argument("--results", type=Path, default=RESULTS, metavar="FOLDER",
                   help="the folder of the results files (default: results/)")
    args = p.parse_args(argv)
    if args.write and args.results.resolve() != RESULTS.resolve():
        print("--write takes the table from results/ only (the README describes the committed files); "
              "drop --results", file=sys.stderr)
        return 2
    if not args.results.is_dir():
        print(f"no such folder: {args.results}", file=sys.stderr)
        return 2
    new = table(args.results)
    if args.write:
        from portdock.files import atomic_write_text

        atomic_write_text(README, replace(README.read_text(encoding="utf-8"), new))
    print(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
