"""The README's results-at-a-glance table, generated from the results files in ``results/``.

Every figure in it is read from a results file through the readers the book uses
(:func:`portdock.results.load_results` and :func:`portdock.results.summarize` for the
experiment's files, :func:`portdock.pbt_ray.load_results` for the Ray files)::

    python tools/readme_results.py           # print the table
    python tools/readme_results.py --write   # put it into README.md, between its markers

``tests/test_readme.py`` fails when the README's table differs from what this prints, so
after a results file is recomputed, run it with ``--write``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
BEGIN, END = "<!-- results table: python tools/readme_results.py --write -->", "<!-- end of results table -->"


def _steps(ci) -> str:
    """``median [low, high]`` of a bootstrap interval of env steps, in thousands."""
    def k(v):
        return "n.r." if not np.isfinite(v) else f"{v / 1000:.0f} k"
    if not np.isfinite(ci.low):
        return "not reached"
    return f"{k(ci.value)} [{k(ci.low)}, {k(ci.high)}]"


def rows(folder: Path = ROOT / "results") -> list[tuple[str, str, str, str, str]]:
    """``(experiment, learner, near-optimal, median env steps [95 % CI], file)`` per row of the table."""
    from portdock import results
    from portdock.pbt_ray import load_results as load_ray

    out = []
    experiments = [("paper_experiment", "Fig. 3, help: the chart's action values (a solved model)", None),
                   ("help_chart", "help: the chart's state values (a solved model)", "improved"),
                   ("help_distance", "help: water distance (the map)", "improved"),
                   ("help_none", "no help, the MLP", "improved"),
                   ("eq7", "eq. (7), help: the chart's action values", "ddqn_per")]
    for name, what, only in experiments:
        data = results.load_results(folder / f"{name}.json", check_source=False)
        for arm, s in results.summarize(data).items():
            if only in (None, arm):
                runs = f"{s['reached']} of {s['runs']}"
                if arm == "improved":  # PBT members copy each other: name the populations they belong to
                    pops = data["spec"]["populations"]
                    runs += f" members of {pops} population{'s' if pops > 1 else ''}"
                out.append((what, s["label"], runs, _steps(s["median_steps"]), f"`results/{name}.json`"))
    ports = json.loads((folder / "unseen_ports.json").read_text())["ports"].values()
    out.append((f"{len(ports)} generated ports, CLI defaults (the chart's action values)", "improved learner",
                f"{sum(p['reached'] for p in ports)} of {len(ports)} ports", "-", "`results/unseen_ports.json`"))
    ray = load_ray(folder / "pbt_ray.json", check_source=False)["populations"]
    ratio = np.median([p["ray"]["seconds"] / p["in_process"]["seconds"] for p in ray])
    out.append(("PBT on Ray Tune against in-process", f"{len(ray)} populations", f"Ray {ratio:.1f}x slower",
                "-", "`results/pbt_ray.json`"))
    return out


def table(folder: Path = ROOT / "results") -> str:
    """The Markdown table, with the commits the files were computed at, between the README's markers."""
    from portdock.provenance import source_hash

    lines = ["| experiment | learner | near-optimal | median env steps [95 % CI] | file |",
             "| --- | --- | --- | --- | --- |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows(folder)]
    files = sorted(folder.glob("*.json"))
    provs = [json.loads(f.read_text())["provenance"] for f in files]
    commits = sorted({(p.get("commit") or "unknown")[:7] for p in provs})
    current = sum(p.get("source_hash") == source_hash() for p in provs if "pbt_ray" not in str(p.get("command")))
    n = sum("pbt_ray" not in str(p.get("command")) for p in provs)
    stale = "" if current == n else " (the book refuses the others until they are computed again)"
    lines += ["", f"The files were computed at commit {', '.join(commits)}; {current} of the {n} experiment files "
                  f"by the current learning code{stale}."]
    return "\n".join([BEGIN, *lines, END])


def replace(text: str, new: str) -> str:
    """``text`` with the part between the markers (included) replaced by ``new``."""
    start, end = text.index(BEGIN), text.index(END) + len(END)
    return text[:start] + new + text[end:]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="write the table into README.md")
    args = p.parse_args(argv)
    new = table()
    if args.write:
        from portdock.files import atomic_write_text

        atomic_write_text(README, replace(README.read_text(encoding="utf-8"), new))
    print(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
