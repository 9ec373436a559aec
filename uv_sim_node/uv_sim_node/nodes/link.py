"""The ``link`` node: the tether or acoustic channel between the two computers (DESIGN §7).

Surface and vehicle nodes meet only here. Every relayed message is carried as its serialised
bytes (so its size is what the bit-rate budget charges) through :class:`LinkModel`, and
released when the model says it arrives. Time is the simulator's ``/clock``: each clock tick
releases what is due, so the delay is exact to one physics step.

In ``sync`` pacing (docs/sync.md) each direction takes part in the rounds on its own
(``link/down``, ``link/up``): in a round it submits what came, in one canonical order (by the
stamp a vehicle message carries, a surface message at the round it was sent in), releases
what has arrived by the round's time, and asks the world to stop when the next message is due
(acoustic: and before a message sent now could arrive, half the propagation delay ahead), so
that every delay is exact in sim time however slow the machine. The vehicle's status, which
comes back up from downstream of ``link/down``, is taken one round late.

Topics:
    down (``/surface/<t>`` -> ``/vehicle/<t>``): body_command, sonar_angle/<name>
    up (``/vehicle/<t>`` -> ``/surface/<t>``): imu, depth, sonar/<name>, sonar_ping/<name>,
        interpreter/status
    sub /clock, /surface/position_fix (the ship's tracking fix gives the acoustic range),
        /sync/done (sync)
    pub /link/status (uv_msgs/LinkStatus, 2 Hz of sim time), /sync/done (sync)
"""

from __future__ import annotations

import functools
import importlib
import math
import sys
from collections import deque
from typing import Any, cast

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from uv_msgs.msg import LinkStatus
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.link_model import LinkMode, LinkModel, LinkSpec
from uv_sim_node.core.sync import NEVER, Pacing, ceil_to_step
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.convert import ns_to_stamp, stamp_s
from uv_sim_node.nodes.shell import LATEST, RELIABLE, declare_scenario, run_node
from uv_sim_node.nodes.sync import (
    Participant,
    declare_pacing,
    declare_timeout,
    has_header,
    raw_stamp_ns,
)

STATUS_PERIOD = 0.5  # s of sim time
DIRECTIONS = ("down", "up")
# The vehicle's status comes back up from downstream of link/down: a cycle, taken a round late.
LAGGED = ("interpreter/status",)


def message_class(type_name: str) -> type:
    """``pkg/msg/Name`` to the generated Python class.

    Raises:
        ConfigError: not of that form or no such message.
    """
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] != "msg":
        raise ConfigError("topics", "a type must look like pkg/msg/Name", type_name)
    try:
        cls: type = getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise ConfigError("topics", "no such message type", type_name) from None
    return cls


def relayed_topics(vehicle_name: str) -> dict[str, list[tuple[str, str]]]:
    """The topics the link carries for a vehicle, per direction: (relative name, type)."""
    vehicle = load_vehicle(vehicle_name)
    down = [("body_command", "uv_msgs/msg/BodyCommand")]
    up = [
        ("imu", "sensor_msgs/msg/Imu"),
        ("depth", "uv_msgs/msg/Depth"),
        ("interpreter/status", "uv_msgs/msg/InterpreterStatus"),
    ]
    for sonar in vehicle.sonars:
        if sonar.steerable:
            down.append((f"sonar_angle/{sonar.name}", "std_msgs/msg/Float64"))
            up.append((f"sonar_ping/{sonar.name}", "uv_msgs/msg/SonarPing"))
        else:
            up.append((f"sonar/{sonar.name}", "sensor_msgs/msg/Range"))
    return {"down": down, "up": up}


class LinkNode(Node):
    """Thin shell around :class:`LinkModel`."""

    def __init__(self) -> None:
        super().__init__("link")
        scenario = declare_scenario(self)
        spec: LinkSpec = scenario.link
        ship = np.array(
            self.declare_parameter("ship_position", [0.0, 0.0, 0.0]).value, dtype=np.float64
        )
        if ship.shape != (3,) or not np.all(np.isfinite(ship)):
            raise ConfigError("ship_position", "must be 3 finite numbers (NED, m)", ship.tolist())
        self.ship = ship
        self.model = LinkModel(spec)
        self.spec = spec
        self.t = 0.0
        pacing = declare_pacing(self, scenario)
        timeout = declare_timeout(self)
        self.dt_ns = round(scenario.dt * 1e9)
        self.parts = {
            d: Participant(self, f"link/{d}", pacing, functools.partial(self._on_round, d),
                           timeout)
            for d in DIRECTIONS
        }  # fmt: skip
        self.sync = pacing is Pacing.SYNC
        # An ideal tether (no delay, no bit-rate limit, no loss) passes every message on at
        # once, in sync too: the order across topics changes nothing, and relaying as the
        # world publishes overlaps the work instead of piling it up at the round's end.
        self.ideal = (
            spec.mode is LinkMode.TETHER
            and math.isinf(spec.bit_rate)
            and spec.loss_probability == 0.0
            and spec.latency == 0.0
        )
        self.stamped: dict[tuple[str, str], bool] = {}
        # Messages that came before the first /clock: the link does not know the time yet, and
        # one submitted at t = 0 would be released at once, ahead of its propagation delay.
        self.heard_clock = False
        self.before_clock: deque[tuple[str, str, bytes]] = deque(maxlen=2 * spec.max_queue)
        # Until the first fix arrives (1 Hz), the range is the scenario's starting point's.
        self.range = float(np.linalg.norm(scenario.initial.position - ship))
        self.next_status = 0.0
        # /clock before the relayed topics: rclpy's executor serves the subscriptions that are
        # ready together in the order they were made, so after a stall the newest time is read
        # before the messages that waited with it (a message submitted at a stale time arrives
        # early by the stall; seen as 0.02 s instead of 0.52 s in a CI run).
        if not self.sync:
            self.create_subscription(Clock, "/clock", self._on_clock, LATEST)
        self.publishers_: dict[tuple[str, str], Any] = {}
        topics = relayed_topics(scenario.vehicle)
        sides = {"down": ("/surface", "/vehicle"), "up": ("/vehicle", "/surface")}
        for direction in DIRECTIONS:
            src, dst = sides[direction]
            part = self.parts[direction]
            for name, type_name in topics[direction]:
                cls = message_class(type_name)
                self.stamped[(direction, name)] = has_header(cls)
                self.publishers_[(direction, name)] = part.publisher(cls, f"{dst}/{name}", RELIABLE)
                part.subscribe(
                    cls,
                    f"{src}/{name}",
                    lambda data, d=direction, n=name: self._on_message(d, n, data),
                    RELIABLE,
                    raw=True,
                    lag=1 if name in LAGGED else 0,
                    hold=not self.ideal,
                )
        self.pub_status = self.create_publisher(LinkStatus, "/link/status", RELIABLE)
        # The range from the ship's own tracking fix (1 Hz, ~0.3 m noise: ~0.2 ms of delay), as
        # an acoustic modem would know it; the true state at 50 Hz would cost more CPU than the
        # rest of the link at high real-time factors. In sync each direction takes the fixes
        # in its own rounds, in order with what it submits.
        for direction in DIRECTIONS if self.sync else ("down",):
            self.parts[direction].subscribe(
                PointStamped, "/surface/position_fix", self._on_fix, RELIABLE
            )
        for part in self.parts.values():
            part.start()
        self.get_logger().info(
            f"link {spec.mode.value}: {sum(len(v) for v in topics.values())} topics, "
            f"bit rate {spec.bit_rate:g} bit/s, loss {spec.loss_probability:g}"
        )

    def _on_message(self, direction: str, name: str, data: bytes) -> None:
        if self.spec.mode is LinkMode.TETHER and (
            self.publishers_[(direction, name)].get_subscription_count() == 0
        ):
            return  # a tether has no budget to spend: nobody listens, nothing to carry
        if self.sync and self.ideal:
            self.model.submit(self.model_time(direction), direction, (name, data), len(data), 0.0)
            self._release(direction)
            return
        if self.sync:
            # Sent when the vehicle stamped it (an up message with a header), else in the
            # round it came in (the surface's messages are all made in rounds).
            part = self.parts[direction]
            t_ns = part.round_ns
            stamp = raw_stamp_ns(data) if self.stamped[(direction, name)] else None
            if direction == "up" and stamp is not None:
                t_ns = min(t_ns, stamp)
            # Never before the direction's previous message: a lagged input (the interpreter's
            # status, a round late) can carry a stamp older than the IMU already sent (found
            # by the fault campaign: the link with a latency stopped on "t goes backwards").
            t = max(t_ns * 1e-9, self.model.clock(direction))
            self.model.submit(t, direction, (name, data), len(data), self.range)
            return
        if self.spec.delayed and not self.heard_clock:
            self.before_clock.append((direction, name, data))
            return
        self.model.submit(self.t, direction, (name, data), len(data), self.range)
        # A tether has no delay: release at once rather than at the next clock tick.
        self._release()

    def _on_fix(self, msg: PointStamped) -> None:
        p = msg.point
        self.range = float(np.linalg.norm(np.array([p.x, p.y, p.z]) - self.ship))

    def _on_clock(self, msg: Clock) -> None:
        self.t = stamp_s(msg.clock)
        if not self.heard_clock:
            self.heard_clock = True
            for direction, name, data in self.before_clock:
                self.model.submit(self.t, direction, (name, data), len(data), self.range)
            self.before_clock.clear()
        self._release()
        if self.t >= self.next_status:
            self.next_status = self.t + STATUS_PERIOD
            self._publish_status(msg)

    def model_time(self, direction: str) -> float:
        """s: the sync time of the direction now (the round it last closed)."""
        return max(0, self.parts[direction].ledger.finished_ns) * 1e-9

    def _release(self, direction: str | None = None) -> None:
        if direction is None:
            t = self.t
        elif self.ideal:
            t = self.model_time(direction)
        else:
            t = self.parts[direction].round_ns * 1e-9
        for d, payload in self.model.poll(t, direction):
            name, data = cast("tuple[str, bytes]", payload)
            self.publishers_[(d, name)].publish(data)

    def _on_round(self, direction: str, t_ns: int) -> int:
        """Sync: what came in this round is submitted; release what is due, and say when the
        next message is (or, acoustic, when one sent now could be) due."""
        self.t = max(self.t, t_ns * 1e-9)
        self._release(direction)
        if direction == "down" and self.t >= self.next_status:
            self.next_status = self.t + STATUS_PERIOD
            self._publish_status(Clock(clock=ns_to_stamp(t_ns)))
        wants: list[int] = []
        arrival = self.model.next_arrival(direction)
        if arrival is not None:
            # The step at or after it (to the model's 1 ps tolerance on arrival times).
            wants.append(ceil_to_step(math.ceil(arrival * 1e9 - 1e-3), self.dt_ns))
        delay = self.spec.delay(self.range)
        if direction == "up" and delay > 0.0:
            # A vehicle message made after this round arrives no earlier than its delay later:
            # look again before then (half of it: the range may shrink between two fixes).
            wants.append(t_ns + max(self.dt_ns, round(0.5 * delay * 1e9)))
        return min(wants) if wants else NEVER

    def _publish_status(self, clock: Clock) -> None:
        stats = self.model.stats
        msg = LinkStatus()
        msg.header.stamp = clock.clock
        msg.mode = self.spec.mode.value
        msg.delay = float(stats.delay)
        msg.range = float(self.range)
        msg.bit_rate = float(self.spec.bit_rate)
        per = [stats.down, stats.up]
        msg.sent = [int(s.sent) for s in per]
        msg.delivered = [int(s.delivered) for s in per]
        msg.lost = [int(s.lost) for s in per]
        msg.dropped_queue = [int(s.dropped_queue) for s in per]
        msg.queued = [int(s.queued) for s in per]
        self.pub_status.publish(msg)


def main(args: list[str] | None = None) -> int:
    """Run the link until stopped."""
    return run_node("link", LinkNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
