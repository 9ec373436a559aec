"""The ``command_player`` node: plays a scenario's open-loop body-wrench schedule.

Stands on the surface side where a controller will stand: it sends ``inputs.body_wrench`` of the
scenario as uv_msgs/BodyCommand at ``command_rate`` (Hz of sim time). Paced by ``/clock``
messages rather than a sim-time timer, which falls behind above real time.

Parameters:
    command_rate (Hz of sim time, default the scenario's ``graph.command_rate``)
    min_subscribers (default 0): publish nothing until this many subscriptions have matched
        ``/surface/body_command`` (the link and, say, a test or a recorder that must hear every
        command; the simulator's ``wait_for_subscribers`` counts subscriptions it has
        discovered, which is not the same as matched to this publisher).

In ``sync`` pacing (docs/sync.md) it takes part in the rounds: it asks the world to stop at
each command time and sends the command in that round (``min_subscribers`` is not needed:
the world starts once every participant's reader is matched).

Topics:
    sub /clock (realtime), /sync/done (sync)
    pub /surface/body_command (uv_msgs/BodyCommand), /sync/done (sync)
"""

from __future__ import annotations

import sys

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from uv_msgs.msg import BodyCommand
from uv_sim_node.nodes.convert import body_command, next_seq, ns_to_stamp
from uv_sim_node.nodes.shell import (
    LATEST,
    RELIABLE,
    declare_float,
    declare_int,
    declare_scenario,
    run_node,
)
from uv_sim_node.nodes.sync import Participant, declare_pacing, declare_timeout


class CommandPlayerNode(Node):
    """Publishes the scheduled wrench each 1/command_rate of sim time."""

    def __init__(self) -> None:
        super().__init__("command_player")
        scenario = declare_scenario(self)
        rate = declare_float(
            self, "command_rate", scenario.graph.command_rate, minimum=0.0, strict=True
        )
        self.min_subscribers = declare_int(self, "min_subscribers", 0)
        self.schedule = scenario.body_wrench
        self.period_ns = round(1e9 / rate)
        self.next_ns = 0
        self.seq = 0
        self.sync = Participant(
            self, "command_player", declare_pacing(self, scenario), self._on_round,
            declare_timeout(self),
        )  # fmt: skip
        self.pub = self.sync.publisher(BodyCommand, "/surface/body_command", RELIABLE)
        if self.sync.sync:
            self.sync.start()
        else:
            self.create_subscription(Clock, "/clock", self._on_clock, LATEST)

    def _on_round(self, t_ns: int) -> int:
        """Sync: the command of this round, if it is a command time; the next one's time."""
        if t_ns >= self.next_ns:
            self._send(t_ns)
        return self.next_ns

    def _on_clock(self, msg: Clock) -> None:
        if self.pub.get_subscription_count() < self.min_subscribers:
            return
        now_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        # While the simulator holds the world at t = 0 waiting for the graph, answer every
        # clock tick: the first command may be lost to discovery, and its answer starts the run.
        if now_ns < self.next_ns and now_ns > 0:
            return
        self._send(now_ns)

    def _send(self, now_ns: int) -> None:
        # Stay on the grid of the schedule: k * period, whatever the clock's jitter.
        self.next_ns = (now_ns // self.period_ns + 1) * self.period_ns
        wrench = self.schedule.at(now_ns * 1e-9)
        self.seq = next_seq(self.seq)
        self.pub.publish(body_command(ns_to_stamp(now_ns), self.seq, wrench, "command_player"))


def main(args: list[str] | None = None) -> int:
    """Run until stopped."""
    return run_node("command_player", CommandPlayerNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
