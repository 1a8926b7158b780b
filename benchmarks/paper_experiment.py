"""The paper's convergence experiment (DQN, Double DQN, Double DQN + PER, the improved learner).

Runs the command line's ``experiment`` subcommand (:func:`portdock.cli.main`) from a
checkout, so it is the same as ``python -m portdock experiment paper``, and its results
record that command; see :mod:`portdock.experiment` for the options::

    python benchmarks/paper_experiment.py --seeds 10     # full: 10 seeds per arm, 2 populations of 10
    python benchmarks/paper_experiment.py --quick        # 3 seeds per arm, one population of 4

It resumes an interrupted run, writes ``results/paper_experiment.json`` (or
``results/paper_experiment_quick.json`` with ``--quick``) with the provenance, and prints
the summary table: runs that reached near-optimal, median and IQM env steps to it with
95 % bootstrap intervals, the training seconds, the share of later evaluations that stay
near-optimal ("kept") and the spread of the final score. Nothing is asserted.
"""

from __future__ import annotations

import sys

from portdock.cli import main

if __name__ == "__main__":
    sys.exit(main(["experiment", *sys.argv[1:]]))
