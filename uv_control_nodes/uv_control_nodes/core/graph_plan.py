"""Which nodes run a scenario through the graph, with which parameters: what run.sh starts.

One home for the graph's description (README "The node graph"): the nodes every run has, the
controller node of each mode, the remappings that put each source of demands on its own topic
under the supervisor, what the simulator waits for before t = 0, and, in sync pacing, who
takes part in the rounds (docs/sync.md). ``scripts/run.sh`` prints nothing of its own about
the graph: it starts the processes this plan lists (``tools/graph_plan.py`` prints it), and the
graph tests start the same plan.

References:
    DESIGN §1 (the node table), docs/supervision.md (sources and remappings), docs/sync.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uv_control_nodes.core.closed_loop import mode_of
from uv_control_nodes.core.modes import TELEOP, Mode
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import Scenario
from uv_sim_node.core.sync import Pacing, parse_pacing

__all__ = ["CONTROLLER_NODES", "GraphPlan", "NodeLaunch", "plan_graph"]

CONTROLLER_NODES: dict[Mode, str] = {
    Mode.ORIENTATION: "orientation_controller",
    Mode.POSITION: "position_controller",
    Mode.BOTTOM_FOLLOW: "bottom_follower",
    Mode.ALVIN_AUTOPILOT: "alvin_autopilot",
}
"""The controller node (executable, node name and sync participant) of each automatic mode."""

SIM = "uv_sim_node"
CONTROL = "uv_control_nodes"


@dataclass(frozen=True)
class NodeLaunch:
    """One process of the graph.

    Args:
        package: the ROS package.
        executable: its executable (and node name).
        params: ``-p name:=value`` pairs.
        remaps: ``-r from:=to`` pairs.
        sim_time: ``use_sim_time:=true`` (every node but the simulator and the recorder).
    """

    package: str
    executable: str
    params: tuple[tuple[str, str], ...] = ()
    remaps: tuple[tuple[str, str], ...] = ()
    sim_time: bool = True

    def ros_args(self) -> list[str]:
        """``--ros-args -p ... -r ...`` for the command line."""
        args = ["--ros-args"]
        for name, value in self.params:
            args += ["-p", f"{name}:={value}"]
        if self.sim_time:
            args += ["-p", "use_sim_time:=true"]
        for old, new in self.remaps:
            args += ["-r", f"{old}:={new}"]
        return args


@dataclass(frozen=True)
class GraphPlan:
    """The processes of one run, in the order to start them (the simulator last).

    Args:
        name: the scenario's name.
        source: its file.
        mode: the control mode ("" open loop: the command player is the manual source).
        pacing: realtime or sync.
        realtime_factor: sim s per wall s (in sync a ceiling; 0 none).
        duration: s of sim time.
        nodes: the processes.
        participants: sync only: the participant names the world waits for.
    """

    name: str
    source: str
    mode: str
    pacing: Pacing
    realtime_factor: float
    duration: float
    nodes: tuple[NodeLaunch, ...]
    participants: tuple[str, ...] = field(default=())

    @property
    def recorder(self) -> NodeLaunch | None:
        """The bag recorder, if the run records (it is stopped last)."""
        return next((n for n in self.nodes if n.executable == "bag_record"), None)


def _number(value: float | None, default: float, name: str, *, zero_ok: bool) -> float:
    if value is None:
        return default
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not zero_ok):
        rule = ">= 0" if zero_ok else "> 0"
        raise ConfigError(name, f"must be {rule}", value)
    return float(value)


def plan_graph(
    scenario: Scenario,
    *,
    pacing: str | None = None,
    realtime_factor: float | None = None,
    duration: float | None = None,
    bag: str = "",
    progress_path: str = "",
    view_port: int | None = None,
) -> GraphPlan:
    """The graph that runs ``scenario`` (run.sh's options override the scenario's).

    Args:
        scenario: the scenario.
        pacing: ``realtime`` or ``sync`` (default the scenario's ``graph.pacing``).
        realtime_factor: default the scenario's; 0 (sync only): as fast as the graph goes.
        duration: s of sim time, default the scenario's (0: until stopped).
        bag: record every topic into this bag directory ("" none).
        progress_path: the simulator's progress file ("" none).
        view_port: start the Foxglove view (``foxglove_view``) on this port of 127.0.0.1
            (None: no view). It only listens: never waited for, never a sync participant.

    Raises:
        ConfigError: a bad option or a control mode with no node, naming the value.
    """
    chosen = parse_pacing(pacing if pacing is not None else scenario.graph.pacing.value,
                          "--pacing")  # fmt: skip
    sync = chosen is Pacing.SYNC
    rtf = _number(realtime_factor, scenario.graph.realtime_factor, "realtime_factor",
                  zero_ok=sync)  # fmt: skip
    run_for = _number(duration, scenario.duration, "duration", zero_ok=True)
    mode = mode_of(scenario.control, scenario.source) if scenario.control else ""
    common = (("scenario", scenario.source), ("pacing", chosen.value))
    nodes = [
        NodeLaunch(SIM, "link", common),
        NodeLaunch(CONTROL, "thruster_interpreter", common),
        NodeLaunch(
            CONTROL,
            "supervisor",
            (
                *common,
                ("mode", mode or Mode.MANUAL.value),
                ("owner", "scenario"),
                ("wait_for_source", TELEOP),
            ),
        ),
    ]
    participants = ["link/down", "link/up", "thruster_interpreter", "supervisor"]
    # The world does not start before these listen: every node on sim time has /clock
    # subscribers (its own and its time source's: at least one each), and the ship's fix goes
    # straight to the surface (the supervisor, the position controller, the recorder), so its
    # readers must be there at t = 0 or the supervisor may hear no fix for the first seconds.
    fix_readers = 1
    if mode:
        controller = CONTROLLER_NODES[Mode(mode)]
        nodes.append(NodeLaunch(CONTROL, "teleop", common))
        # The controller's output on its own topic, which the supervisor forwards.
        nodes.append(
            NodeLaunch(
                CONTROL,
                controller,
                common,
                (("/surface/body_command", f"/surface/{mode}/body_command"),),
            )
        )
        participants.append(controller)
        fix_readers += mode == Mode.POSITION.value
    else:
        # Open loop: the command player plays the schedule as the manual source (no teleop).
        nodes.append(
            NodeLaunch(
                CONTROL,
                "command_player",
                common,
                (("/surface/body_command", f"/surface/{TELEOP}/body_command"),),
            )
        )
        participants.append("command_player")
    clock_readers = len(nodes)
    waits = [f"/clock={clock_readers}", f"/surface/position_fix={fix_readers + bool(bag)}"]
    if bag:
        # The recorder, told every node of the graph, makes its ready subscription once it
        # listens to every topic they publish; the simulator waits for it.
        graph_nodes = ", ".join(f"'{n.executable}'" for n in (*nodes,)) + ", 'simulator'"
        nodes.append(NodeLaunch(SIM, "bag_record", (("path", bag), ("nodes", f"[{graph_nodes}]")),
                                sim_time=False))  # fmt: skip
        waits.append("/bag_recorder/ready=1")
    if view_port is not None:
        if not 0 <= view_port <= 65535:
            raise ConfigError("--view-port", "must be a port number 0..65535", view_port)
        # Not on sim time: it stamps with the messages' own stamps, and a time source would
        # subscribe to /clock with nobody watching.
        nodes.append(NodeLaunch(SIM, "foxglove_view", (("scenario", scenario.source),
                                                       ("port", str(view_port))),
                                sim_time=False))  # fmt: skip
    sim_params: list[tuple[str, str]] = [
        *common, ("realtime_factor", repr(rtf)), ("duration", repr(run_for)),
        ("wait_for_subscribers", "[" + ", ".join(f"'{w}'" for w in waits) + "]"),
    ]  # fmt: skip
    if sync:
        sim_params.append(("sync_participants", "[" + ", ".join(f"'{p}'" for p in participants)
                           + "]"))  # fmt: skip
    else:
        # The first thruster command that comes back through the link and the interpreter
        # (the answer to t = 0) starts the clock.
        sim_params.append(("wait_for_command", "true"))
    if progress_path:
        sim_params.append(("progress_path", progress_path))
    nodes.append(NodeLaunch(SIM, "simulator", tuple(sim_params), sim_time=False))
    return GraphPlan(
        name=scenario.name,
        source=scenario.source,
        mode=mode,
        pacing=chosen,
        realtime_factor=rtf,
        duration=run_for,
        nodes=tuple(nodes),
        participants=tuple(participants) if sync else (),
    )
