"""Generated scenarios: worlds, targets and policies nobody tuned for, and what ◁ does on them.

:mod:`cbdsl.scenarios.generate` makes seeded worlds (random start and goal,
obstacles, narrow doors, hand targets placed with the arm's kinematics) and the
policies of the shipped shapes; :mod:`cbdsl.scenarios.shortest` is the fine-grid
shortest collision-free path of the base's footprint; :mod:`cbdsl.scenarios.suite`
runs them and measures the acceptance figures (docs/scenarios.md).
``python3 tasks.py scenarios`` is the command line.
"""

from cbdsl.scenarios.generate import KINDS, Scenario, generate, policy_text
from cbdsl.scenarios.shortest import clearance_grid, shortest_path
from cbdsl.scenarios.suite import figures, measure, run_scenario

__all__ = [
    "KINDS",
    "Scenario",
    "clearance_grid",
    "figures",
    "generate",
    "measure",
    "policy_text",
    "run_scenario",
    "shortest_path",
]
