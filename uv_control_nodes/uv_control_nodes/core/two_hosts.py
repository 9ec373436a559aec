"""Two computers for real: the graph in Linux network namespaces, and a bad network between.

``scripts/two_hosts.sh`` runs run.sh's graph (:mod:`uv_control_nodes.core.graph_plan`) split
over network namespaces on one machine: the surface computer and the vehicle computer, each
on its own address, DDS discovering across the interfaces between them. This module is the
plain logic of it, with no processes of its own: which namespace each node runs in, the
``ip``/``tc``/``nft`` command lines that make and remove the network, the impairments (loss, a
rate limit, a partition, netem's delay and jitter where the kernel has it) and the partition's
schedule in sim time. ``tools/two_hosts.py`` runs the commands.

The layout (three namespaces; addresses of ``10.77.0.0/24`` by default)::

    uv-vehicle 10.77.0.1 (tether0) --+                     +-- (tether0) 10.77.0.2 uv-surface
                                     +-- br0 10.77.0.3 ----+
                                         uv-world

* ``vehicle``: the vehicle's computer: ``thruster_interpreter`` and the ``link``. The link node
  is the channel's model (delay = range / c, bit rate, seeded loss) and has no separate ends:
  it runs here, so that what crosses the network is what crosses a tether (the surface's
  ``/surface/body_command`` down, the vehicle's ``/surface/imu``, depth, sonars and the
  interpreter's status up), and so that the vehicle's safety path (link, interpreter and its
  watchdog, on the world's clock) needs nothing of the surface.
* ``surface``: the surface computer: ``supervisor``, teleop or the command player, the mode's
  controller.
* ``world``: the simulator, which is the sea and the vehicle's hull, thrusters and sensors,
  the ship's tracking fix and, through ``/clock``, *both* computers' time. On two real
  machines each computer has its own clock; here the nodes tick on ``/clock`` (no sim-time
  timers), so a simulator inside the vehicle's namespace would stop the surface's time during
  a partition, and the supervisor could not notice a lost link until it healed. The bag
  recorder and the Foxglove view run here too: they see both sides, whatever the network
  between them does. The world's namespace holds the bridge joining the two veth pairs.

The impairments are on the tether only (vehicle <-> surface): nf_tables rules in each side's
``input`` hook match the other side's address (so unicast and multicast discovery alike);
the rate limit is an HTB class on each side's egress for packets to the other side (a u32
filter); netem (delay, jitter) is added under that class only when the kernel has it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

from uv_control_nodes.core.graph_plan import GraphPlan, NodeLaunch
from uv_sim_node.core.errors import ConfigError

__all__ = [
    "SIDES",
    "Impairments",
    "Network",
    "Partition",
    "fastdds_profile",
    "launch_lines",
    "parse_partition",
    "partition_active",
    "side_of",
    "sim_time_of_progress",
    "split_plan",
]

VEHICLE, SURFACE, WORLD = "vehicle", "surface", "world"
SIDES = (VEHICLE, SURFACE, WORLD)
"""The namespaces, in the order they are made."""

_SIDE_OF_EXE = {
    "link": VEHICLE,
    "thruster_interpreter": VEHICLE,
    "simulator": WORLD,
    "bag_record": WORLD,
    "foxglove_view": WORLD,
}
"""Every other executable of a plan (supervisor, teleop, command player, controllers) is the
surface's."""

TABLE = "uv_tether"
"""The nf_tables table (family ``inet``) of the loss rule."""
PARTITION_TABLE = "uv_partition"
"""The nf_tables table of a partition: made when it starts, deleted when it ends."""
TETHER = "tether0"
"""Each side's interface (its peer is on the world's bridge)."""
BRIDGE = "br0"
_NAME = re.compile(r"^[a-z][a-z0-9-]{0,9}$")


def side_of(node: NodeLaunch | str) -> str:
    """The namespace a node of the plan runs in: ``vehicle``, ``surface`` or ``world``."""
    exe = node if isinstance(node, str) else node.executable
    return _SIDE_OF_EXE.get(exe, SURFACE)


def split_plan(plan: GraphPlan) -> dict[str, list[NodeLaunch]]:
    """The plan's nodes per side, each in the plan's start order (the simulator last)."""
    out: dict[str, list[NodeLaunch]] = {s: [] for s in SIDES}
    for node in plan.nodes:
        out[side_of(node)].append(node)
    return out


@dataclass(frozen=True)
class Partition:
    """The tether cut from ``start`` for ``seconds`` (s of sim time)."""

    start: float
    seconds: float

    @property
    def end(self) -> float:
        """When it heals (s of sim time)."""
        return self.start + self.seconds


def parse_partition(text: str) -> Partition:
    """``START:SECONDS`` (s of sim time) to a :class:`Partition`.

    Raises:
        ConfigError: not two numbers, a start < 0 or a length <= 0.
    """
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        start, seconds = float(parts[0]), float(parts[1])
    except ValueError:
        raise ConfigError("--partition", "must be START:SECONDS (s of sim time)", text) from None
    if not (math.isfinite(start) and start >= 0.0):
        raise ConfigError("--partition", "START must be >= 0", text)
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise ConfigError("--partition", "SECONDS must be > 0", text)
    return Partition(start, seconds)


def partition_active(partition: Partition | None, t: float) -> bool:
    """Whether the tether is cut at sim time ``t``: ``start <= t < start + seconds``."""
    return partition is not None and partition.start <= t < partition.end


_PROGRESS_T = re.compile(r"\bt=\s*(-?[0-9.]+)")


def sim_time_of_progress(text: str) -> float | None:
    """The sim time (s) in the simulator's progress file, None when there is none yet.

    The file is ``FRACTION<TAB>t=  12.3/...``; an empty or half-written one gives None.
    """
    _, _, line = text.partition("\t")
    match = _PROGRESS_T.search(line)
    if match is None:
        return None
    try:
        return float(match.group(1))
    except ValueError:
        return None


def _check_number(name: str, value: float | None, *, high: float | None = None) -> None:
    if value is None:
        return
    if not math.isfinite(value) or value < 0.0 or (high is not None and value > high):
        rule = f"must be in 0..{high:g}" if high is not None else "must be >= 0"
        raise ConfigError(name, rule, value)


@dataclass(frozen=True)
class Impairments:
    """What the tether does wrong (each direction alike).

    Args:
        loss: % of UDP packets dropped (nf_tables ``numgen random``); None for none.
        rate_kbit: the rate limit (kbit/s, HTB) of the traffic to the other side; None none.
        delay_ms: netem's delay (ms); None none. Only where the kernel has netem.
        jitter_ms: netem's jitter (ms), with ``delay_ms``.
        partition: the tether cut for a while (sim time), or None.
    """

    loss: float | None = None
    rate_kbit: float | None = None
    delay_ms: float | None = None
    jitter_ms: float | None = None
    partition: Partition | None = field(default=None)

    def __post_init__(self) -> None:
        """Check every value.

        Raises:
            ConfigError: naming the option and the value.
        """
        _check_number("--loss", self.loss, high=100.0)
        _check_number("--delay", self.delay_ms)
        _check_number("--jitter", self.jitter_ms)
        if self.rate_kbit is not None and not (
            math.isfinite(self.rate_kbit) and self.rate_kbit > 0.0
        ):
            raise ConfigError("--rate", "must be > 0 kbit/s", self.rate_kbit)
        if self.jitter_ms and not self.delay_ms:
            raise ConfigError("--jitter", "needs --delay", self.jitter_ms)

    @property
    def wants_netem(self) -> bool:
        """Whether netem is asked for (a delay or a jitter)."""
        return bool(self.delay_ms)

    def describe(self) -> str:
        """One line for the log: ``loss 20%, rate 64 kbit/s, partition 3-6 s``."""
        parts = []
        if self.loss:
            parts.append(f"loss {self.loss:g}% of UDP each way")
        if self.rate_kbit:
            parts.append(f"rate {self.rate_kbit:g} kbit/s each way")
        if self.delay_ms:
            jitter = f" +- {self.jitter_ms:g}" if self.jitter_ms else ""
            parts.append(f"delay {self.delay_ms:g}{jitter} ms (netem)")
        if self.partition:
            p = self.partition
            parts.append(f"partition {p.start:g}-{p.end:g} s of sim time")
        return ", ".join(parts) or "none"


@dataclass(frozen=True)
class Network:
    """The namespaces and their addresses.

    Args:
        prefix: the namespaces are ``PREFIX-vehicle``, ``PREFIX-surface``, ``PREFIX-world``.
        subnet: the first three octets of the /24 (vehicle .1, surface .2, world .3).
    """

    prefix: str = "uv"
    subnet: str = "10.77.0"

    def __post_init__(self) -> None:
        """Check the names (they become namespace names).

        Raises:
            ConfigError: a prefix that is not 1-10 of [a-z0-9-] starting with a letter, or a
                subnet that is not three octets.
        """
        if not _NAME.match(self.prefix):
            raise ConfigError("--netns-prefix", "must be 1-10 of a-z, 0-9, '-'", self.prefix)
        octets = self.subnet.split(".")
        if len(octets) != 3 or not all(o.isdigit() and 0 <= int(o) <= 255 for o in octets):
            raise ConfigError("--subnet", "must be three octets like 10.77.0", self.subnet)

    def netns(self, side: str) -> str:
        """The namespace of a side."""
        return f"{self.prefix}-{side}"

    def address(self, side: str) -> str:
        """The side's address (no prefix length)."""
        return f"{self.subnet}.{SIDES.index(side) + 1}"

    def peer(self, side: str) -> str:
        """The other end of the tether (vehicle <-> surface)."""
        return SURFACE if side == VEHICLE else VEHICLE

    def exec_prefix(self, side: str) -> list[str]:
        """``ip netns exec NS`` for a command in a side's namespace."""
        return ["ip", "netns", "exec", self.netns(side)]

    def up(self) -> list[list[str]]:
        """The commands that make the network (run in order; :meth:`down` undoes them)."""
        world = self.netns(WORLD)
        cmds = [["ip", "netns", "add", self.netns(s)] for s in SIDES]
        cmds += [["ip", "-n", self.netns(s), "link", "set", "lo", "up"] for s in SIDES]
        cmds += [
            ["ip", "-n", world, "link", "add", BRIDGE, "type", "bridge", "mcast_snooping", "0"],
            ["ip", "-n", world, "addr", "add", f"{self.address(WORLD)}/24", "dev", BRIDGE],
            ["ip", "-n", world, "link", "set", BRIDGE, "up"],
            ["ip", "-n", world, "route", "add", "224.0.0.0/4", "dev", BRIDGE],
        ]
        for side in (VEHICLE, SURFACE):
            ns, port = self.netns(side), f"to-{side}"
            veth = ["ip", "link", "add", TETHER, "netns", ns, "type", "veth", "peer", "name",
                    port, "netns", world]  # fmt: skip
            cmds += [
                veth,
                ["ip", "-n", world, "link", "set", port, "master", BRIDGE],
                ["ip", "-n", world, "link", "set", port, "up"],
                ["ip", "-n", ns, "addr", "add", f"{self.address(side)}/24", "dev", TETHER],
                ["ip", "-n", ns, "link", "set", TETHER, "multicast", "on", "up"],
                # DDS's discovery multicast (239.255.0.1) leaves by the tether.
                ["ip", "-n", ns, "route", "add", "224.0.0.0/4", "dev", TETHER],
            ]
        return cmds

    def down(self) -> list[list[str]]:
        """The commands that remove everything :meth:`up` made.

        Each may fail harmlessly when it was not made; deleting a namespace deletes its
        interfaces, qdiscs and rules.
        """
        return [["ip", "netns", "delete", self.netns(s)] for s in reversed(SIDES)]

    def impair(self, imp: Impairments, *, netem: bool) -> list[list[str]]:
        """The commands of the loss and the rate limit, on both sides of the tether.

        With ``netem`` (the kernel has it) also netem's delay and jitter under the HTB class.
        """
        cmds: list[list[str]] = []
        for side in (VEHICLE, SURFACE):
            ns, peer = self.netns(side), self.address(self.peer(side))
            if imp.loss:
                cmds += [
                    ["ip", "netns", "exec", ns, "nft", "add", "table", "inet", TABLE],
                    ["ip", "netns", "exec", ns, "nft", "add chain inet " + TABLE
                     + " input { type filter hook input priority 0; policy accept; }"],
                    ["ip", "netns", "exec", ns, "nft", "add", "rule", "inet", TABLE, "input",
                     "ip", "saddr", peer, "meta", "l4proto", "udp", "numgen", "random", "mod",
                     "100", "<", f"{round(imp.loss):d}", "drop"],
                ]  # fmt: skip
            shaped = bool(imp.rate_kbit) or (netem and imp.wants_netem)
            if shaped:
                tc = ["ip", "netns", "exec", ns, "tc"]
                rate = f"{imp.rate_kbit:g}kbit" if imp.rate_kbit else "10gbit"
                cmds += [
                    [*tc, "qdisc", "add", "dev", TETHER, "root", "handle", "1:", "htb"],
                    [*tc, "class", "add", "dev", TETHER, "parent", "1:", "classid", "1:10", "htb",
                     "rate", rate, "ceil", rate, "quantum", "1514"],
                    [*tc, "filter", "add", "dev", TETHER, "parent", "1:", "protocol", "ip",
                     "prio", "1", "u32", "match", "ip", "dst", f"{peer}/32", "flowid", "1:10"],
                ]  # fmt: skip
                if netem and imp.wants_netem:
                    delay = [f"{imp.delay_ms:g}ms"]
                    if imp.jitter_ms:
                        delay.append(f"{imp.jitter_ms:g}ms")
                    cmds.append([*tc, "qdisc", "add", "dev", TETHER, "parent", "1:10",
                                 "handle", "10:", "netem", "delay", *delay])  # fmt: skip
        return cmds

    def unimpair(self) -> list[list[str]]:
        """The commands that take :meth:`impair`'s loss and rate limit off again.

        Each may fail harmlessly where there was none.
        """
        cmds: list[list[str]] = []
        for side in (VEHICLE, SURFACE):
            ns = self.netns(side)
            cmds.append(["ip", "netns", "exec", ns, "nft", "delete", "table", "inet", TABLE])
            cmds.append(["ip", "netns", "exec", ns, "tc", "qdisc", "del", "dev", TETHER, "root"])
        return cmds

    def netem_probe(self) -> list[list[str]]:
        """Add and remove a netem qdisc on the vehicle's tether.

        The first fails with "Specified qdisc kind is unknown" where the kernel has no netem.
        """
        tc = ["ip", "netns", "exec", self.netns(VEHICLE), "tc", "qdisc"]
        return [[*tc, "add", "dev", TETHER, "root", "handle", "9:", "netem", "delay", "0ms"],
                [*tc, "del", "dev", TETHER, "root", "handle", "9:"]]  # fmt: skip

    def partition(self, cut: bool) -> list[list[str]]:
        """Cut the tether (drop everything from the other side, on both sides) or heal it."""
        cmds: list[list[str]] = []
        for side in (VEHICLE, SURFACE):
            nft = ["ip", "netns", "exec", self.netns(side), "nft"]
            if cut:
                cmds += [
                    [*nft, "add", "table", "inet", PARTITION_TABLE],
                    [*nft, "add chain inet " + PARTITION_TABLE
                     + " input { type filter hook input priority -10; policy accept; }"],
                    [*nft, "add", "rule", "inet", PARTITION_TABLE, "input", "ip", "saddr",
                     self.address(self.peer(side)), "drop"],
                ]  # fmt: skip
            else:
                cmds.append([*nft, "delete", "table", "inet", PARTITION_TABLE])
        return cmds


HEARTBEAT_NS = 50_000_000
"""ns: the reliable writers' heartbeat period across the tether (Fast DDS's default is 3 s)."""

_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<!-- scripts/two_hosts.sh: this side's Fast DDS on its own address only (UDPv4, no shared
     memory, no loopback), so that everything it says to the other side crosses the network. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tether_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>{address}</address></interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="uv_{side}" is_default_profile="true">
      <rtps>
        <userTransports><transport_id>tether_udp</transport_id></userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <!-- A reliable writer repairs a lost sample when its reader answers a heartbeat, and
         holds the newer ones back until then: at Fast DDS's default 3 s period a 0.5 s cut of
         the tether, or 5 % loss, stalled the link's streams for seconds (fault campaign). -->
    <data_writer profile_name="uv_{side}_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>{heartbeat_ns}</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
"""


def fastdds_profile(network: Network, side: str) -> str:
    """The Fast DDS XML profile of a side's processes (``FASTRTPS_DEFAULT_PROFILES_FILE``).

    Every namespace shares the machine's ``/dev/shm`` and its ``/etc/machine-id``, so Fast DDS
    would take the other side for a process of its own host: its shared-memory transport
    could carry data past the veth (and past the impairments), and a peer's loopback
    locators would point into the sender's own namespace. The profile keeps one transport,
    UDPv4 on the side's own address.
    """
    return _PROFILE.format(address=network.address(side), side=side, heartbeat_ns=HEARTBEAT_NS)


def launch_lines(plan: GraphPlan, network: Network) -> list[Sequence[str]]:
    """One line per process in start order: ``NETNS PACKAGE EXECUTABLE ARGS...``."""
    return [(network.netns(side_of(n)), n.package, n.executable, *n.ros_args()) for n in plan.nodes]
