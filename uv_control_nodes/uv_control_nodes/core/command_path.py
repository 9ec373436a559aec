"""A controller's demand on its way to the thrusters, as the graph carries it (batch runs).

In the graph a controller's body demand goes to the supervisor, which forwards the wrench
components its mode routes from that source (the others are zero: ch. 5.1's "not both at
once" on the RCV-150 included), down the link, to the thruster interpreter, which judges it
(fresh, finite, within ``max_demand_factor`` of the vehicle's reach: else the previous output
stays) and allocates it. The closed-loop batch run sends every demand down this same path, so
that it gives the graph's thrust to the bit (docs/sync.md).

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 1 (the supervisor), ch. 5.4 (the remote
    micro).
"""

from __future__ import annotations

import numpy as np

from uv_control_nodes.core.interpreter import SEQ_MODULUS, InterpreterConfig, ThrusterInterpreter
from uv_control_nodes.core.modes import Mode
from uv_control_nodes.core.supervisor import Capabilities, routes
from uv_sim_node.core.allocation import Allocation, Allocator
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

__all__ = ["CommandPath"]


class CommandPath:
    """Supervisor routing and the interpreter for one controller's demands.

    Args:
        vehicle: the vehicle.
        mode: the supervisor's mode (its routes from the mode's own controller apply; a route
            from another source, like the yaw hold under position, has no source here).
        watchdog_timeout: s, the interpreter's (the scenario's ``graph.watchdog_timeout``).
    """

    def __init__(self, vehicle: VehicleParams, mode: Mode, watchdog_timeout: float) -> None:
        caps = Capabilities.from_vehicle(vehicle)
        self.routed = np.zeros(6, dtype=bool)
        for r in routes(mode, caps):
            if r.source == mode.value:
                self.routed[list(r.axes)] = True
        self._axes = np.flatnonzero(self.routed)
        self.interpreter = ThrusterInterpreter(
            Allocator(vehicle), InterpreterConfig(watchdog_timeout=watchdog_timeout)
        )
        self._seq = 0

    def forward(self, t: float, demand: FloatArray) -> Allocation:
        """The thrusters' command after a body-wrench demand at sim time ``t`` (s).

        The routed components are allocated, or the previous command stays if the interpreter
        refuses the demand.
        """
        # As Supervisor._combine: the routed components copied, the others zero.
        # (np.where(self.routed, demand, 0.0), by indexing: the same copies, a third the cost)
        wrench = np.zeros(6)
        wrench[self._axes] = np.asarray(demand, dtype=np.float64)[self._axes]
        self._seq = (self._seq + 1) % SEQ_MODULUS  # as the supervisor's uint32 seq
        self.interpreter.on_command(t, self._seq, wrench)
        self.interpreter.tick(t)
        return self.interpreter.output()
