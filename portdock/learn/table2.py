"""The paper's Table II, value by value: what :mod:`portdock.learn.improved` keeps, changes, and why.

Documentation, not learning code: :func:`portdock.provenance.source_hash` leaves it out.
Chapter 8 prints it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TableRow", "TABLE_II"]


@dataclass(frozen=True)
class TableRow:
    """One value of the paper's Table II (or a setting it leaves open) and what this package does with it."""

    parameter: str
    paper: str
    """the paper's value ("not given" where Table II has none)"""
    here: str
    kept: bool
    why: str
    measured: tuple = ()
    """the rows of ``benchmarks/reward_alone.py`` (its ``VARIANTS``) that measure this choice;
    chapter 8 prints their figures from ``benchmarks/results/reward_alone.json``"""


#: Every value of the paper's Table II, and the settings it leaves open: kept, or changed and why.
TABLE_II = (
    TableRow("Q-network", "a CNN", "a table", False,
             "regression to Q* itself: the MLP's greedy policy never docks from both starts, the table's does "
             "(chapter 3); the decisive action gaps (~0.2) are tiny against values from -50 to +10"),
    TableRow("optimizer", "not given", "SGD, α = 0.5", False,
             "plain SGD at learning_rate = α x minibatch moves a drawn value α of the way to the mean of its "
             "targets, eq. (1); Adam learns the table more slowly", ("alpha_02", "adam")),
    TableRow("minibatch", "32", "64", False,
             "8 updates of 64 per step of the 16 episodes, 32 replayed transitions per env step; fewer "
             "updates per step reach the berth later or not at all", ("replay_2", "replay_4", "replay_16")),
    TableRow("replay memory size", "10 000", "300 000", False,
             "the whole budget is kept: with 100 000, tuning runs that had been near-optimal fell back once "
             "their first data were overwritten; the marina has 2 540 x 4 state-actions"),
    TableRow("discount factor", "0.9", "0.99", False,
             "with 0.9 and the book's +10 at the berth the discounted optimum does not dock from the marina's "
             "starts (the berth, discounted over the voyage, is worth less than the expansion penalties paid on "
             "the way); with a much larger berth reward it does (chapter 8 computes both). On a port where even "
             "the optimum of 0.99 is not near-optimal, choose_gamma takes 0.995 or 0.999 before training"),
    TableRow("initial learning rate", "1e-4", "α 0.25 .. 0.75", False,
             "PBT draws each member's rate log-uniformly from [0.5, 1.5] x α = 0.5 (for SGD on the table; "
             "Table II's 1e-4 is a rate for a network's weights); each baseline was swept over that range and "
             "the experiment trains it at its best rate (experiment.TUNED_ALPHA: DQN and Double DQN 0.25, "
             "Double DQN + PER 0.75)", ("alpha_02", "alpha_075", "dqn", "dqn_alpha_025",
                                                                  "dqn_alpha_075", "uniform", "uniform_alpha_025",
                                                                  "uniform_alpha_075")),
    TableRow("initial exploration", "1", "1", True,
             "ε starts at 1 and falls to 0.1 over the first 5 % of the budget (linear for the baselines, eq. (7) "
             "fitted for the improved learner); a constant 0.1 does as well: the table's optimistic start "
             "explores", ("epsilon_constant",)),
    TableRow("Huber threshold", "not given", "100", False,
             "the squared error on this reward scale (collisions -50): a threshold of 1 clips collisions",
             ("huber_1",)),
    TableRow("reward scale", "not given", "berth +10, step -0.1, collision -50", False,
             "the book's rewards as they are; every reward x 0.1 and x 10 is measured (the exact scores do not "
             "change with the scale, so only the learning does)", ("reward_x01", "reward_x10")),
    TableRow("iterations in model update", "10^4", "1 250 and 50", False,
             "two readings, both set: 1 250 env steps between PBT rounds (10^4 would give 50 rounds in the "
             "marina's budget) and 50 updates between copies into the target network, chosen over 250 by a "
             "10-seed comparison (benchmarks/results/reward_alone_target.json); soft updates at the same time "
             "constant (τ = 0.02) do about as well, so the paper's hard copy is kept; copies every 250 and "
             "1 000 updates and τ = 0.004 are measured", ("target_250", "target_1000", "target_soft", "target_soft_0004")),
    TableRow("multi-step returns", "1 step", "1 step", True,
             "the paper's one-step target of eqs. (3)-(4); 3- and 10-step returns (cut where the episode "
             "terminates, bootstrapped where the time limit cuts it) are measured", ("n_step_3", "n_step_10")),
    TableRow("parallel nodes", "10", "10", True, "10 members, one stacked network, one batched call for all"),
    TableRow("α", "0.5", "0.5", True, "priority exponent of eq. (5); uniform replay is measured", ("uniform",)),
    TableRow("β", "0.5", "0.5", True, "importance-weight exponent, fixed"),
)
