"""What every node of the graph shares: the scenario parameter and QoS profiles."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from uv_sim_node.core.scenario import Scenario, load_scenario

# Deep queues: this shared VM freezes for up to ~110 ms; a depth of 10 lost bursts of messages
# at 200 msg/s and up, a depth of 1000 did not (notes/ros2-from-wheels.md).
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                      reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                    reliability=ReliabilityPolicy.RELIABLE)


def declare_scenario(node: Node) -> Scenario:
    """Declare the ``scenario`` parameter (a shipped name or a file) and load it.

    Raises:
        ConfigError: a bad scenario file (the caller logs it and exits with code 2).
    """
    name = node.declare_parameter("scenario", "default").value
    return load_scenario(str(name))


def stamp(node: Node):  # type: ignore[no-untyped-def]
    """The node clock's now as a message stamp (sim time under use_sim_time)."""
    return node.get_clock().now().to_msg()
