"""``batch`` with the controllers: open-loop scenarios as uv_sim_node's batch, and scenarios
with a ``control`` section closed loop (:func:`~uv_control_nodes.core.closed_loop.run_closed_loop`).

Same arguments, output and exit codes as ``uv_sim_node``'s ``batch`` (its module docstring);
``scripts/batch.sh`` runs this one.
"""

from __future__ import annotations

import sys

from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_sim_node.core.batch import BatchResult, run_open_loop
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.tools import batch as sim_batch


def run_any(scenario: Scenario) -> BatchResult:
    """Closed loop when the scenario has a ``control`` section, open loop otherwise."""
    if not scenario.control:
        return run_open_loop(scenario)
    result = run_closed_loop(scenario)
    return BatchResult(t=result.t, states=result.states, thrust=result.thrust)


def main(argv: list[str] | None = None) -> int:
    """Entry point (errors become one line and an exit code)."""
    return sim_batch.main(argv, run_any)


if __name__ == "__main__":
    sys.exit(main())
