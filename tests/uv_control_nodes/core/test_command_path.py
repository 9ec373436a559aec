"""A demand's way to the thrusters in batch (core/command_path.py) as the graph carries it."""

from __future__ import annotations

import numpy as np

from uv_control_nodes.core.command_path import CommandPath
from uv_control_nodes.core.modes import Mode
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.vehicle import load_vehicle


def test_position_on_the_rcv150_forwards_the_forces_only() -> None:
    """Ch. 5.1 on the RCV-150: under position the moments are not forwarded (no yaw hold
    without an orientation controller): the thrust is the allocation of the forces alone."""
    vehicle = load_vehicle("rcv150")
    path = CommandPath(vehicle, Mode.POSITION, watchdog_timeout=1.0)
    demand = np.array([20.0, -10.0, 5.0, 1.0, 2.0, 30.0])
    out = path.forward(0.0, demand)
    expected = Allocator(vehicle).allocate(np.array([20.0, -10.0, 5.0, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(out.thrust, expected.thrust)


def test_orientation_forwards_the_moments_only() -> None:
    """mdl6 under orientation: forces are not the orientation controller's to command."""
    vehicle = load_vehicle("mdl6")
    out = CommandPath(vehicle, Mode.ORIENTATION, 1.0).forward(0.0, np.array([5.0, 0, 0, 1, 2, 3]))
    expected = Allocator(vehicle).allocate(np.array([0.0, 0, 0, 1, 2, 3]))
    np.testing.assert_array_equal(out.thrust, expected.thrust)


def test_a_refused_demand_keeps_the_previous_command() -> None:
    """Beyond max_demand_factor (2x what the vehicle can do) the interpreter refuses it, as in
    the graph: the thrusters keep the last good command."""
    vehicle = load_vehicle("rcv150")
    path = CommandPath(vehicle, Mode.POSITION, 1.0)
    good = path.forward(0.0, np.array([20.0, 0, 0, 0, 0, 0])).thrust.copy()
    reach = Allocator(vehicle).max_wrench[0]
    out = path.forward(0.1, np.array([5.0 * reach, 0, 0, 0, 0, 0]))
    np.testing.assert_array_equal(out.thrust, good)
