"""The ``sim`` benchmark suite runs and reports every figure it promises (no timing asserted)."""

from __future__ import annotations

import math

from cbdsl.bench import sim
from cbdsl.bench.runner import SUITES


def test_sim_suite_reports_its_figures() -> None:
    assert "cbdsl.bench.sim" in SUITES
    records = {r.name: r for r in sim.run(quick=True)}
    for backend in ("pymunk", "kinematic"):
        for figure in ("period_50ms", "period_50ms_arm_still", "period_20ms", "realtime"):
            record = records[f"sim.{backend}.{figure}"]
            assert math.isfinite(record.value) and record.value > 0
        main = records[f"sim.{backend}.period_50ms"]
        assert main.target == 0.2 * sim.TICK_BUDGET_US
        assert main.reference == "bare pymunk steps" and main.ratio is not None
        fraction = records[f"sim.{backend}.tick_fraction_50ms"]
        assert fraction.value == main.value / sim.TICK_BUDGET_US
