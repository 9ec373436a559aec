"""``batch`` with the controllers: open-loop scenarios as uv_sim_node's batch, and scenarios
with a ``control`` section closed loop (:func:`~uv_control_nodes.core.closed_loop.run_closed_loop`).

Same arguments, output and exit codes as ``uv_sim_node``'s ``batch`` (its module docstring);
``scripts/batch.sh`` runs this one.
"""

from __future__ import annotations

import math
import os
import sys
from typing import TYPE_CHECKING

# A batch run's matrices are 3x3 to 6x8: OpenBLAS's threads only cost there. On a busy 2-core
# machine a threaded scipy.linalg.expm of a 4x4 (the bottom follower's track observer redesigns
# with it) took ~6 ms against ~50 us on one thread, the same bits (the products' blocks are not
# split along their sums). Set before numpy loads OpenBLAS; a user's own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from uv_sim_node.core.batch import BatchResult, extra_columns, run_open_loop
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.tools import batch as sim_batch

if TYPE_CHECKING:
    from uv_control_nodes.core.closed_loop import ClosedLoopResult

_SETPOINT_NAMES = {
    "orientation": ("sp_roll", "sp_pitch", "sp_yaw"),
    "position": ("sp_x", "sp_y", "sp_z"),
}


def run_any(scenario: Scenario) -> BatchResult:
    """Closed loop when the scenario has a ``control`` section, open loop otherwise."""
    if not scenario.control:
        return run_open_loop(scenario)
    # The controllers are imported only for a closed-loop run (an open-loop command's start
    # is most of its time: see docs/ensemble.md, Speed).
    from uv_control_nodes.core.closed_loop import run_closed_loop  # noqa: PLC0415
    from uv_control_nodes.core.run_summary import closed_loop_summary  # noqa: PLC0415

    result = run_closed_loop(scenario)
    return BatchResult(
        t=result.t,
        states=result.states,
        thrust=result.thrust,
        columns=closed_loop_columns(scenario, result),
        summary=closed_loop_summary(scenario, result),
    )


def closed_loop_columns(scenario: Scenario, result: ClosedLoopResult) -> dict[str, FloatArray]:
    """The CSV columns of a closed-loop run after the state: the thrust per thruster and the
    altitude (as open loop), then, held from each controller sample to the next, the set point
    (``sp_roll``... or ``sp_x``..., ``sp_<i>`` for other modes), the body demand
    (``demand_X`` ... ``demand_N``) and every value of the controller's ``log()``."""
    from uv_control_nodes.core.closed_loop import mode_of  # noqa: PLC0415

    terrain = load_terrain(scenario.terrain) if scenario.terrain else None
    vehicle = load_vehicle(scenario.vehicle)
    columns = extra_columns(vehicle.thrusters, result.thrust, result.states, terrain)
    steps = len(result.t)
    if len(result.sample_t) == 0:
        return columns
    period = result.sample_t[1] - result.sample_t[0] if len(result.sample_t) > 1 else math.inf
    every = max(1, round(period / scenario.dt)) if math.isfinite(period) else steps
    held = np.minimum(np.arange(steps) // every, len(result.sample_t) - 1)
    width = result.setpoints.shape[1]
    names = _SETPOINT_NAMES.get(mode_of(scenario.control), tuple(f"sp_{i}" for i in range(width)))
    for i, name in enumerate(names[:width]):
        columns[name] = result.setpoints[held, i]
    for i, axis in enumerate("XYZKMN"):
        columns[f"demand_{axis}"] = result.demands[held, i]
    for name, values in result.log.items():
        columns[name if name not in columns else f"log_{name}"] = np.asarray(values)[held]
    return columns


def load_numba_without_scipy() -> None:
    """Load numba's CPU target now, without the scipy.linalg import it would make.

    Loading it (at the first compiled call) imports ``numba.np.arraymath``, which imports
    scipy.linalg (~0.15 s of an open-loop command's ~1.8 s) only to learn whether
    ``np.correlate`` and ``np.convolve`` may use BLAS. No kernel of the project uses them;
    ``np.dot`` and ``np.linalg`` still import scipy when a kernel using them compiles; a
    closed-loop run imports scipy.linalg itself when it designs. Without the import numba
    takes its own loop for those two functions, in this process only.
    """
    name = "scipy.linalg.cython_blas"
    if name in sys.modules:
        return
    sys.modules[name] = None  # type: ignore[assignment]  # an import of it raises ImportError
    try:
        from numba.core.registry import cpu_target  # noqa: PLC0415

        cpu_target.target_context.refresh()
    finally:
        del sys.modules[name]


def main(argv: list[str] | None = None) -> int:
    """Entry point (errors become one line and an exit code)."""
    load_numba_without_scipy()
    return sim_batch.main(argv, run_any)


if __name__ == "__main__":
    sys.exit(main())
