"""The console scripts of this package's nodes (see ``uv_sim_node.nodes.entry``)."""

from __future__ import annotations

from uv_sim_node.nodes.entry import start


def thruster_interpreter() -> int:
    """``thruster_interpreter``."""
    return start("uv_control_nodes.nodes.thruster_interpreter")


def command_player() -> int:
    """``command_player``."""
    return start("uv_control_nodes.nodes.command_player")


def orientation_controller() -> int:
    """``orientation_controller``."""
    return start("uv_control_nodes.nodes.orientation_controller")


def position_controller() -> int:
    """``position_controller``."""
    return start("uv_control_nodes.nodes.position_controller")


def supervisor() -> int:
    """``supervisor``."""
    return start("uv_control_nodes.nodes.supervisor")


def teleop() -> int:
    """``teleop``."""
    return start("uv_control_nodes.nodes.teleop")


def joy_evdev() -> int:
    """``joy_evdev``."""
    return start("uv_control_nodes.nodes.joy_evdev")


def keyboard_teleop() -> int:
    """``keyboard_teleop``."""
    return start("uv_control_nodes.nodes.keyboard_teleop")


def bottom_follower() -> int:
    """``bottom_follower``."""
    return start("uv_control_nodes.nodes.bottom_follower")


def alvin_autopilot() -> int:
    """``alvin_autopilot``."""
    return start("uv_control_nodes.nodes.alvin_autopilot")
