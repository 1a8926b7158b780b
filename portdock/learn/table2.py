"""The paper's Table II, value by value: what :mod:`portdock.learn.improved` keeps, changes, and why.

Documentation, not learning code: :func:`portdock.provenance.source_hash` leaves it out.
Chapter 8 prints it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TableRow", "TABLE_II"]


@dataclass(frozen=True)
class TableRow:
    """One value of the paper's Table II and what this package does with it."""

    parameter: str
    paper: str
    here: str
    kept: bool
    why: str


#: Every value of the paper's Table II: kept, or changed and why (with the measurement).
TABLE_II = (
    TableRow("minibatch", "32", "64", False,
             "2 updates of 64 per step of the 16 episodes, 8 sampled transitions per env step; on the marina "
             "the learner is arithmetic-bound, and large_port_config's 4 updates of 256 cost 8 times as much; "
             "chapter 8's experiment measures what 8 per env step reach with the chart's action values as help"),
    TableRow("replay memory size", "10 000", "300 000", False,
             "the whole budget is kept: with 100 000, tuning runs that had been near-optimal fell back once "
             "their first data were overwritten; the marina has 2 540 x 4 state-actions"),
    TableRow("discount factor", "0.9", "0.99", False,
             "with 0.9 and the book's +10 at the berth the discounted optimum does not dock from the "
             "marina's starts: the berth reward, discounted over the whole voyage, is worth less than the "
             "expansion penalties paid on the way (chapter 3 splits the return by component)"),
    TableRow("initial learning rate", "1e-4", "1e-4 .. 1e-3", False,
             "PBT draws each member's initial rate log-uniformly from [1e-4, 1e-3], Table II's value the "
             "lowest; a first tuning population drawn from [3e-4, 3e-3] ended at its low end (chapter 8 plots "
             "where the experiment's populations went)"),
    TableRow("initial exploration", "1", "1", True, "ε starts at 1 (eq. (7) fitted so that ε(0) = 1)"),
    TableRow("iterations in model update", "10^4", "1 250", False,
             "read as updates between PBT rounds; with 2 updates per step of the 16 episodes, 10^4 would "
             "give 3 rounds in the marina's budget of 314 000 env steps, 1 250 gives 31 (one every 10 000 "
             "env steps)"),
    TableRow("parallel nodes", "10", "10", True, "10 members, one stacked network, one batched call for all"),
    TableRow("α", "0.5", "0.5", True, "priority exponent of eq. (5)"),
    TableRow("β", "0.5", "0.5", True, "importance-weight exponent, fixed"),
)
