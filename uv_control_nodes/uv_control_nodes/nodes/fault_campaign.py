"""The fault campaign (``scripts/faults.sh``): start the graph, inject each fault, judge, sum up.

    faults.sh [--profile ci|full] [--only GLOB] [--out DIR] [--list]

Each run of :func:`uv_control_nodes.core.faults.campaign` starts run.sh's graph of its mode
(with the bag recorder), isolated on a ROS domain of its own, and an observer node of this
process on the same domain: it hears ``/clock``, ``/sim/state``, the interpreter's thruster
commands and the supervisor's status, asks the supervisor for the mode again after each fault,
and publishes the bad messages itself. Process faults are signals to the node's process (a
killed node is restarted; a restarted supervisor comes up in manual), network faults are the
two-hosts layout's nf_tables and HTB rules (``core/two_hosts.py``), the sonar's are the
simulator's ``sensor_faults``, the link's delay its ``latency``. After each run the verdicts
(``core/faults.judge``) are printed; at the end the table, and ``DIR/faults.md`` and
``DIR/faults.json`` are written.

Exit codes: 0 every fault handled, 1 some leaked, 2 a bad option.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, NoReturn

import rclpy
import yaml
from ament_index_python.packages import get_package_prefix
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PointStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, Joy, Range
from std_msgs.msg import Empty

from uv_control_nodes.core.faults import (
    SOAK_MEMORY_MIB,
    STOP_WALL_S,
    Fault,
    Record,
    Run,
    Verdict,
    bag_shortfall,
    campaign,
    expect,
    judge,
    soak,
    table,
)
from uv_control_nodes.core.graph_plan import GraphPlan, NodeLaunch, plan_graph
from uv_control_nodes.core.two_hosts import Impairments, Network, fastdds_profile, side_of
from uv_msgs.msg import (
    BodyCommand,
    Depth,
    SonarPing,
    SupervisorStatus,
    ThrusterCommand,
    VehicleState,
)
from uv_msgs.srv import SetMode, SetSetpoint
from uv_sim_node.core.bags import recover, typestore
from uv_sim_node.core.domains import next_domain
from uv_sim_node.core.errors import UvError
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.vehicle import load_vehicle
from uv_sim_node.nodes.shell import LATCHED

PREFIX = "[faults] "
GATE = "/faults/gate"
FIRST = 6.0  # s of sim time before the first fault: the loop settled, the mode in force
SYNC_TIMEOUT = 10.0
"""s of wall time the world waits for a silent participant before it goes on without it (the
default): at 2 s, a live node starved at a load of 15 was taken for a dead one (the soak)."""
HOLD_S = 2.0  # s of sim time a mode accepted again must hold to count as recovered
INJECTED_SEQ = 4_000_000_000
"""The body_seq of the campaign's bad thruster commands (the interpreter's count from 1)."""
REFUSAL_WORDS = ("no update", "clip", "refus", "reject", "invalid", "not finite", "ignor", "bad ")


def _log(text: str) -> None:
    print(PREFIX + text, file=sys.stderr, flush=True)


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"faults.sh: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _parser() -> argparse.ArgumentParser:
    p = _OneLineParser(prog="faults.sh", description=__doc__.splitlines()[0])
    p.add_argument("--profile", default="full", choices=("ci", "full"))
    p.add_argument("--only", default="*", help="runs whose name matches this glob")
    p.add_argument("--out", default="", help="results and logs (default runs/faults-DATE)")
    p.add_argument("--list", action="store_true", help="list the runs and faults, run nothing")
    p.add_argument(
        "--soak",
        type=float,
        default=0.0,
        metavar="HOURS",
        help="the soak instead: HOURS of sim time of position_step, a fault every "
        "--every s (issue 14.4)",
    )
    p.add_argument(
        "--every",
        type=float,
        default=300.0,
        metavar="S",
        help="s of sim time between the soak's faults (default 300)",
    )
    p.add_argument("--run-one", default="", help=argparse.SUPPRESS)  # a run inside a netns
    return p


# --- the processes ----------------------------------------------------------------------


def _executable(pkg: str, exe: str) -> str:

    return str(Path(get_package_prefix(pkg)) / "lib" / pkg / exe)


@dataclass
class Graph:
    """The run's processes, started from a :class:`GraphPlan` like run.sh does."""

    plan: GraphPlan
    logdir: Path
    env: dict[str, str]
    prefix: Callable[[NodeLaunch], list[str]] = lambda _n: []
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    launches: dict[str, NodeLaunch] = field(default_factory=dict)
    restarts: dict[str, int] = field(default_factory=dict)

    def start(self, launch: NodeLaunch) -> None:
        name = launch.executable
        self.launches[name] = launch
        n = self.restarts.get(name, 0)
        log = self.logdir / (f"{name}.log" if n == 0 else f"{name}.{n}.log")
        cmd = [*self.prefix(launch), _executable(launch.package, name), *launch.ros_args()]
        with log.open("wb") as out:
            self.procs[name] = subprocess.Popen(
                cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env
            )

    def start_all(self) -> None:
        for n in self.plan.nodes:
            self.start(n)

    def restart(self, name: str, **params: str) -> None:
        old = self.launches[name]
        kept = tuple((k, v) for k, v in old.params if k not in params)
        self.restarts[name] = self.restarts.get(name, 0) + 1
        self.start(replace(old, params=kept + tuple(params.items())))

    def signal(self, name: str, sig: int) -> None:
        self.procs[name].send_signal(sig)

    def logs(self) -> dict[str, str]:
        return {p.stem: p.read_text(errors="replace") for p in sorted(self.logdir.glob("*.log"))}

    def stop(self) -> dict[str, int]:
        """SIGINT to all but the recorder, then the recorder (it has seen everything)."""
        rec = self.procs.get("bag_record")
        for proc in self.procs.values():
            if proc is not rec and proc.poll() is None:
                proc.send_signal(signal.SIGCONT)
                proc.send_signal(signal.SIGINT)
        codes: dict[str, int] = {}
        for name, proc in self.procs.items():
            if proc is rec:
                continue
            codes[name] = _wait(proc)
        if rec is not None:
            if rec.poll() is None:
                rec.send_signal(signal.SIGCONT)
                rec.send_signal(signal.SIGINT)
            codes["bag_record"] = _wait(rec)
        return codes


def _wait(proc: subprocess.Popen[bytes]) -> int:
    try:
        return proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -9


# --- the observer -------------------------------------------------------------------------


class Observer:
    """The campaign's node: hears the graph, asks the supervisor, injects bad messages."""

    def __init__(self, domain: int) -> None:
        self.rclpy = rclpy
        self.context = Context()
        # Ctrl-C is the campaign's to handle (stop the graph, write what it has), not rclpy's:
        # its handler shut the context down and left the campaign waiting on a dead node.
        rclpy.init(
            context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO
        )
        self.node = rclpy.create_node("fault_campaign", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
        )
        latched = LATCHED  # the supervisor's status is latched
        self.now = 0.0
        self.wall_of_last_clock = time.monotonic()
        self.commands: list[tuple[float, list[float]]] = []
        self.applied: list[tuple[float, list[float], float]] = []
        self.status: list[tuple[float, str, str, float]] = []
        self.states = 0
        self.body_seq = 0
        self.bodies: list[tuple[int, float, float]] = []  # (seq, stamp s, wall s) as heard
        self.state_walls: list[float] = []  # when each /sim/state came (wall s)
        self.kill_wall = math.nan  # when the recorder was killed (wall s), if it was
        self.kills: dict[str, list[float]] = {}  # node -> when it was SIGKILLed (wall s)
        self.subs = [
            self.node.create_subscription(Clock, "/clock", self._on_clock, 10),
            self.node.create_subscription(VehicleState, "/sim/state", self._on_state, qos),
            self.node.create_subscription(
                ThrusterCommand, "/vehicle/thruster_command", self._on_command, qos
            ),
            self.node.create_subscription(
                SupervisorStatus, "/surface/supervisor/status", self._on_status, latched
            ),
            self.node.create_subscription(BodyCommand, "/surface/body_command", self._on_body, qos),
        ]
        self.set_mode = self.node.create_client(SetMode, "/surface/supervisor/set_mode")
        self.set_setpoint = self.node.create_client(SetSetpoint, "/surface/supervisor/set_setpoint")
        self.pubs: dict[str, Any] = {}
        self.qos = qos

    def _on_clock(self, msg: Any) -> None:
        self.now = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.wall_of_last_clock = time.monotonic()

    def _on_state(self, msg: Any) -> None:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.states += 1
        self.applied.append((t, list(msg.thrust), float(msg.position[2])))
        self.state_walls.append(time.monotonic())

    def _on_command(self, msg: Any) -> None:
        if msg.body_seq >= INJECTED_SEQ:
            return  # the campaign's own bad message, not the interpreter's
        self.commands.append((self.now, list(msg.thrust)))

    def _on_body(self, msg: Any) -> None:
        self.body_seq = int(msg.seq)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.bodies.append((self.body_seq, stamp, time.monotonic()))

    def _on_status(self, msg: Any) -> None:
        self.status.append(
            (self.now, msg.mode, msg.last_fallback_reason, float(msg.last_fallback_time))
        )

    @property
    def mode(self) -> str:
        return self.status[-1][1] if self.status else ""

    def spin_until(self, done: Callable[[], bool], wall_s: float) -> bool:
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if done():
                return True
        return done()

    def matched(self) -> bool:
        return all(s.get_publisher_count() > 0 for s in self.subs[:3])

    def open_gate(self) -> None:

        self.node.create_subscription(Empty, GATE, lambda _m: None, 1)

    def call(self, client: Any, request: Any, wall_s: float = 20.0) -> tuple[bool, str]:
        """Call and wait for the answer; asked again every 4 s (a request sent before a
        restarted server's reader matched the client is lost, and the client cannot tell)."""
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            if not client.wait_for_service(timeout_sec=max(0.1, end - time.monotonic())):
                break
            future = client.call_async(request)
            self.spin_until(future.done, min(4.0, max(0.1, end - time.monotonic())))
            if future.done():
                res = future.result()
                return bool(res.accepted), str(res.reason)
            client.remove_pending_request(future)
        return False, f"no answer in {wall_s:g} s"

    def ask_mode(self, mode: str) -> tuple[bool, str]:

        return self.call(self.set_mode, SetMode.Request(mode=mode, requester="operator"))

    def publish(self, topic: str, msg: Any) -> None:
        if topic not in self.pubs:
            self.pubs[topic] = self.node.create_publisher(type(msg), topic, self.qos)
            self.spin_until(lambda: self.pubs[topic].get_subscription_count() > 0, 3.0)
        self.pubs[topic].publish(msg)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


# --- bad messages ---------------------------------------------------------------------------

BAD = {"nan": math.nan, "inf": math.inf, "huge": 1e30}
KILL_LOSS_WALL_S = 2.0
RETRY_WALL_S = 1.0  # s of wall time at least between two asks for the mode (_recover)
"""s of wall time a killed recorder may lose (README "Bags": flush_period 1 s + its lag)."""
STALE_S = 60.0
"""s: how old a stale message is, past any legitimate delay (core/contracts.py: 30 s for the
deepest acoustic link and its queue)."""


def _stamp(t: float) -> Any:

    t = max(0.0, min(t, 2.0**31 - 1))
    return Time(sec=int(t), nanosec=round((t - int(t)) * 1e9) % 1_000_000_000)


def bad_message(
    topic: str, kind: str, now: float, thrusters: Sequence[str], seq: int = 1
) -> Any | None:
    """The bad message for ``topic`` (None: ``kind`` does not apply to its type); a body
    command takes ``seq``, the next of the real stream's, so that only its fault is wrong."""

    x = BAD.get(kind, 1.0)
    t = {"stale": now - STALE_S, "future": now + 1e6}.get(kind, now)
    frame = "map" if kind == "frame" else None
    if topic.endswith("body_command"):
        if kind == "length":
            return None
        msg: Any = BodyCommand(source="fault_campaign", seq=seq % 2**32)
        msg.wrench.force.x = x if kind in BAD else 10.0
        msg.header.frame_id = frame or "base_link_frd"
    elif topic == "/vehicle/thruster_command":
        n = len(thrusters) + (3 if kind == "length" else 0)
        names = list(thrusters) + [f"extra{i}" for i in range(n - len(thrusters))]
        msg = ThrusterCommand(
            body_seq=INJECTED_SEQ,
            name=names,
            thrust=[x if kind in BAD else 1.0] * n,
            angle=[0.0] * n,
        )
        msg.header.frame_id = frame or "base_link_frd"
    elif topic.endswith("/imu"):
        if kind == "length":
            return None
        msg = Imu()
        msg.orientation.w = x if kind in BAD else 1.0
        msg.header.frame_id = frame or "base_link_frd"
    elif topic.endswith("/depth"):
        if kind == "length":
            return None
        msg = Depth(depth=x if kind in BAD else 10.0)
        msg.header.frame_id = frame or "map_ned"
    elif topic.endswith("position_fix"):
        if kind == "length":
            return None
        msg = PointStamped()
        msg.point.x = x if kind in BAD else 0.0
        msg.header.frame_id = frame or "map_ned"
    elif topic == "/joy":
        if kind in ("frame", "stale", "future"):
            return None  # joystick drivers stamp with wall time and name frames as they like
        # Wrong length: fewer axes than the mapping reads (more are a bigger pad: harmless).
        axes = [x] * 8 if kind in BAD else [0.5]
        msg = Joy(axes=axes, buttons=[0] * (8 if kind in BAD else 1))
    elif "/sonar_ping/" in topic:
        if kind == "length":
            return None
        msg = SonarPing()
        msg.range = x if kind in BAD else 5.0
        msg.header.frame_id = frame or "base_link_frd"
    elif "/sonar/" in topic:
        if kind == "length":
            return None
        msg = Range(range=x if kind in BAD else 5.0, min_range=0.1, max_range=50.0)
        msg.header.frame_id = frame or f"sonar_{topic.rsplit('/', 1)[1]}"
    else:
        return None
    if hasattr(msg, "header"):
        msg.header.stamp = _stamp(t)
    return msg


def bad_request(service: str, kind: str, mode: str) -> Any | None:

    if service.endswith("set_mode"):
        names = {"nan": "nan", "huge": "x" * 100_000, "length": ""}
        return (
            None if kind not in names else SetMode.Request(mode=names[kind], requester="operator")
        )
    if kind in BAD:
        return SetSetpoint.Request(mode=mode, values=[BAD[kind]] * 3, requester="operator")
    if kind == "length":
        return SetSetpoint.Request(mode=mode, values=[1.0] * 17, requester="operator")
    return None


def applicable(fault: Fault, thrusters: Sequence[str]) -> bool:
    if fault.kind != "value":
        return True
    if fault.target.startswith("/surface/supervisor/"):
        return bad_request(fault.target, fault.value, fault.mode) is not None
    return bad_message(fault.target, fault.value, 10.0, thrusters) is not None


# --- one run ------------------------------------------------------------------------------


def _domain() -> int:
    """``UV_FAULTS_DOMAIN`` (a test's own domain), else one reserved for this campaign
    (core/domains.py, as the tests do): the runs are one after another, each graph stopped
    before the next starts."""
    given = os.environ.get("UV_FAULTS_DOMAIN", "")
    if given.isdigit():
        return int(given)
    domain = next_domain()
    os.environ["UV_FAULTS_DOMAIN"] = str(domain)
    return domain


def _network() -> Network:
    """The two-hosts layout of this campaign: namespaces named for its process, so that two
    campaigns (a user's and a test's) never share one."""
    prefix = os.environ.get("UV_FAULTS_NETNS") or f"uvf{os.getpid() % 100000}"
    os.environ["UV_FAULTS_NETNS"] = prefix
    return Network(prefix=prefix, subnet="10.79.0")


def _scenario_file(run: Run, workdir: Path) -> str:
    source = load_scenario(run.scenario).source
    if not run.link_latency:
        return source
    data = yaml.safe_load(Path(source).read_text())
    data.setdefault("link", {})["latency"] = run.link_latency
    scenario = load_scenario(run.scenario)
    data["terrain"], data["vehicle"] = scenario.terrain, scenario.vehicle
    path = workdir / f"{run.scenario}_latency.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


def _sensor_faults(run: Run, sonars: Sequence[str]) -> list[str]:
    out = []
    for i, f in enumerate(run.faults):
        if f.kind in ("blind", "stuck"):
            t = FIRST + i * run.window
            names = sonars if f.target == "all" else [f.target]
            out += [f"{f.kind}:{name}:{t:g}:{f.amount:g}" for name in names]
    return out


def _plan(run: Run, scenario_file: str, bag: str, sonars: Sequence[str]) -> GraphPlan:
    scenario = load_scenario(scenario_file)
    sync = run.pacing == "sync"
    plan = plan_graph(
        scenario, pacing=run.pacing, realtime_factor=0.0 if sync else 1.0, duration=0.0, bag=bag
    )
    nodes = []
    for n in plan.nodes:
        params = list(n.params)
        if plan.pacing.value == "sync" and n.executable != "bag_record":
            params.append(("sync_timeout", repr(SYNC_TIMEOUT)))
        if n.executable == "simulator":
            params = [
                (k, v[:-1] + f", '{GATE}=1']" if k == "wait_for_subscribers" else v)
                for k, v in params
            ]
            faults = _sensor_faults(run, sonars)
            if faults:
                params.append(("sensor_faults", "[" + ", ".join(f"'{f}'" for f in faults) + "]"))
        if n.executable == "supervisor" and run.mode == "manual":
            params = [(k, "manual" if k == "mode" else v) for k, v in params]
        nodes.append(replace(n, params=tuple(params)))
    return replace(plan, nodes=tuple(nodes))


def _tracebacks(logs: dict[str, str]) -> dict[str, str]:
    out = {}
    for name, text in logs.items():
        if "Traceback (most recent call last)" in text:
            tail = text.split("Traceback (most recent call last)", 1)[1].strip().splitlines()
            out[name] = next((ln for ln in reversed(tail) if ln.strip()), "")[:200]
    return out


def _bag_counts(bag: Path, topics: Sequence[str]) -> dict[str, list[tuple[int, float]]]:
    """Per topic, the bag's messages as ``(seq, stamp s)`` (``seq`` 0 for a type without)."""
    found: dict[str, list[tuple[int, float]]] = {t: [] for t in topics}
    with AnyReader([bag], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in found]
        for conn, _t, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            found[conn.topic].append((int(getattr(msg, "seq", 0)), stamp))
    return found


class Campaign:
    """Runs :class:`Run` s and collects their verdicts."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.verdicts: list[Verdict] = []
        # pid -> (node, [(sim s, RSS MiB)]): every process's memory at each fault and the end.
        self.memory: dict[int, tuple[str, list[tuple[float, float]]]] = {}
        # topic -> (messages the observer heard, in the bag, heard and lacking), at the clean stop.
        self.bag_counts: dict[str, tuple[int, int, int]] = {}

    def _sample_memory(self, graph: Graph, t: float) -> None:
        for name, proc in graph.procs.items():
            rss = _rss_mib(proc.pid) if proc.poll() is None else None
            if rss is not None:
                self.memory.setdefault(proc.pid, (name, []))[1].append((t, rss))

    def run(self, run: Run) -> list[Verdict]:
        slug = run.name.replace("/", "_")
        workdir = self.out / slug
        shutil.rmtree(workdir, ignore_errors=True)
        (workdir / "logs").mkdir(parents=True)
        if run.two_hosts and not os.environ.get("UV_FAULTS_IN_NETNS"):
            return self._run_two_hosts(run, workdir)
        return self._run_here(run, workdir, network=None)

    # The network runs: the network made here, the run itself inside the world's namespace
    # (its observer must be on the world's side of the tether, like the recorder).
    def _run_two_hosts(self, run: Run, workdir: Path) -> list[Verdict]:
        network = _network()
        for cmd in network.down():
            subprocess.run(cmd, capture_output=True, check=False)
        try:
            for cmd in network.up():
                subprocess.run(cmd, capture_output=True, check=True)
            for side in ("vehicle", "surface", "world"):
                (workdir / "logs" / f"fastdds_{side}.xml").write_text(
                    fastdds_profile(network, side)
                )
            env = dict(
                os.environ,
                UV_FAULTS_IN_NETNS="1",
                UV_FAULTS_DOMAIN=str(_domain()),
                ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET",
                FASTRTPS_DEFAULT_PROFILES_FILE=str(workdir / "logs" / "fastdds_world.xml"),
            )
            spec = json.dumps(
                {
                    "mode": run.mode,
                    "faults": [asdict(f) for f in run.faults],
                    "pacing": run.pacing,
                    "two_hosts": True,
                    "window": run.window,
                }
            )
            cmd = [
                "ip",
                "netns",
                "exec",
                network.netns("world"),
                sys.executable,
                "-m",
                "uv_control_nodes.nodes.fault_campaign",
                "--run-one",
                spec,
                "--out",
                str(workdir),
            ]
            done = subprocess.run(cmd, env=env, check=False)
            result = workdir / "verdicts.json"
            if done.returncode not in (0, 1) or not result.exists():
                return [
                    self._failed(f, f"the run in the namespaces exited {done.returncode}")
                    for f in run.faults
                ]
            return [_verdict_from_json(v) for v in json.loads(result.read_text())]
        finally:
            for cmd in network.down():
                subprocess.run(cmd, capture_output=True, check=False)

    def _failed(self, fault: Fault, why: str) -> Verdict:
        return Verdict(fault, expect(fault), (why,), None, 0.0, None, "the run failed")

    def _run_here(self, run: Run, workdir: Path, network: Network | None) -> list[Verdict]:
        in_netns = bool(os.environ.get("UV_FAULTS_IN_NETNS"))
        if in_netns:
            network = _network()
        scenario_file = _scenario_file(run, workdir)
        scenario = load_scenario(scenario_file)
        vehicle = load_vehicle(scenario.vehicle)
        thrusters = [t.name for t in vehicle.thrusters]
        limits = [(t.max_reverse, t.max_forward) for t in vehicle.thrusters]
        lag = max(t.time_constant for t in vehicle.thrusters)
        sonars = [s.name for s in vehicle.sonars]
        bag = workdir / "bag"
        plan = _plan(run, scenario_file, str(bag), sonars)
        domain = _domain()
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED="1")
        if not in_netns:
            env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        prefix: Callable[[NodeLaunch], list[str]] = lambda _n: []  # noqa: E731
        if network is not None:
            net = network

            def prefix(n: NodeLaunch) -> list[str]:
                side = side_of(n)
                profile = workdir / "logs" / f"fastdds_{side}.xml"
                return [
                    "ip",
                    "netns",
                    "exec",
                    net.netns(side),
                    "env",
                    f"FASTRTPS_DEFAULT_PROFILES_FILE={profile}",
                ]

        graph = Graph(plan, workdir / "logs", env, prefix)
        obs = Observer(domain)
        faults = [f for f in run.faults if applicable(f, thrusters)]
        records: list[Record] = []
        unasked: dict[str, int | None] = {}
        try:
            graph.start_all()
            if not obs.spin_until(obs.matched, 90.0):
                raise RuntimeError("the graph's publishers never matched the observer")
            obs.open_gate()
            if not obs.spin_until(lambda: obs.now >= FIRST, 120.0):
                raise RuntimeError(f"the world never reached {FIRST:g} s of sim time")
            for i, fault in enumerate(faults):
                start = FIRST + i * run.window
                self._wait_for(obs, start, 120.0 + run.window, chatty=run.window > 60.0)
                self._sample_memory(graph, obs.now)
                # The link's delay is there from t = 0: so is its window.
                begun = 0.0 if fault.kind == "delay" else obs.now
                rec = Record(start=begun, end=math.inf, limits=limits, lag=lag)
                offsets = {name: len(text) for name, text in graph.logs().items()}
                self._inject(run, fault, graph, obs, network, rec, thrusters)
                end = start + run.window
                obs.spin_until(lambda e=end: obs.now >= e, max(30.0, run.window * 3))  # type: ignore[misc]
                rec.end = obs.now
                if fault.kind == "value":
                    rec.refused = _refusal(graph.logs(), offsets)
                for name, proc in graph.procs.items():
                    code = proc.poll()
                    if code is not None and name not in unasked and not _asked(fault, name):
                        unasked[name] = code
                rec.exits = dict(unasked)
                records.append(rec)
                if fault.kind == "kill" and fault.target == "simulator":
                    break
        except RuntimeError as exc:
            _log(f"{run.name}: {exc}")
            records += [Record(start=math.nan, end=math.nan) for _ in faults[len(records) :]]
        finally:
            self._sample_memory(graph, obs.now)
            codes = graph.stop()
            obs_states = [t for t, _th, _z in obs.applied]
            heard_bodies = list(obs.bodies)
            kills = dict(obs.kills)
            killed_wall = obs.kill_wall
            state_walls = list(obs.state_walls)
            obs.close()
        logs = graph.logs()
        tracebacks = _tracebacks(logs)
        lost: int | None
        if math.isfinite(killed_wall):
            lost = self._killed_bag_loss(bag, workdir, obs_states, state_walls, killed_wall)
        else:
            heard_states = [(0, t, w) for t, w in zip(obs_states, state_walls, strict=True)]
            lost = self._bag_loss(bag, heard_states, heard_bodies, faults, kills)
        verdicts = []
        for fault, rec in zip(faults, records, strict=False):
            if math.isnan(rec.start):
                verdicts.append(self._failed(fault, "the run did not get to this fault"))
                continue
            rec.commands = [c for c in obs.commands if rec.start <= c[0] < rec.end]
            rec.applied = [a for a in obs.applied if rec.start <= a[0] < rec.end]
            rec.status = [s for s in obs.status if s[0] >= rec.start - 1e-9]
            rec.tracebacks = tracebacks
            rec.lost = lost if fault is faults[-1] else None
            bad_exit = {
                n: c for n, c in codes.items() if c not in (0, -14) and not _asked(fault, n)
            }
            if fault is faults[-1]:
                rec.exits.update(bad_exit)
            verdicts.append(judge(fault, rec))
        (workdir / "verdicts.json").write_text(json.dumps([_verdict_json(v) for v in verdicts]))
        return verdicts

    def _bag_loss(
        self,
        bag: Path,
        states: Sequence[tuple[int, float, float]],
        bodies: Sequence[tuple[int, float, float]],
        faults: Sequence[Fault],
        kills: dict[str, list[float]],
    ) -> int | None:
        """Messages the observer heard and the bag lacks (None: not compared), of
        ``/sim/state`` (by stamp) and ``/surface/body_command`` (by seq and stamp), but for
        what a restart or a kill of their publisher keeps from any recorder
        (:func:`~uv_control_nodes.core.faults.bag_shortfall`)."""
        if any(f.target == "bag_record" for f in faults) or not bag.exists():
            return None
        try:
            found = _bag_counts(bag, ["/sim/state", "/surface/body_command"])
        except Exception as exc:
            _log(f"the bag {bag} cannot be read: {exc}")
            return len(states)
        heard = {
            "/sim/state": (states, "simulator"),
            "/surface/body_command": (bodies, "supervisor"),
        }
        self.bag_counts = {
            topic: (
                len(msgs),
                len(found[topic]),
                bag_shortfall(msgs, found[topic], kills.get(publisher, [])),
            )
            for topic, (msgs, publisher) in heard.items()
        }
        return sum(lacking for _h, _b, lacking in self.bag_counts.values())

    @staticmethod
    def _killed_bag_loss(
        bag: Path, workdir: Path, seen: Sequence[float], walls: Sequence[float], killed: float
    ) -> int:
        """``/sim/state`` messages the recorder had for longer than the README's bound when it
        was killed (its ``flush_period``, 1 s, plus its lag, up to 0.85 s measured: 2 s of wall
        time), and which the bag recovered from its complete chunks lacks."""
        fixed = workdir / "recovered"
        try:
            recover(bag, fixed)
            stamps = {t for _seq, t in _bag_counts(fixed, ["/sim/state"])["/sim/state"]}
        except (UvError, OSError) as exc:
            _log(f"the killed recorder's bag {bag} cannot be recovered: {exc}")
            stamps = set()
        due = [t for t, w in zip(seen, walls, strict=True) if w < killed - KILL_LOSS_WALL_S]
        return sum(1 for t in due if t not in stamps)

    @staticmethod
    def _wait_for(obs: Observer, t: float, wall_s: float, *, chatty: bool) -> None:
        """Spin until sim time ``t`` (at most ``wall_s`` of wall time without progress); a
        long wait (the soak's) says where the world is every minute."""
        last, last_t = time.monotonic(), obs.now
        while obs.now < t:
            obs.spin_until(lambda: obs.now >= t, 60.0 if chatty else wall_s)
            if obs.now > last_t:
                last, last_t = time.monotonic(), obs.now
            elif time.monotonic() - last > wall_s:
                return
            if chatty and obs.now < t:
                _log(f"  t = {obs.now:.0f} s of sim time")

    @staticmethod
    def _recover(obs: Observer, rec: Record, mode: str) -> None:
        """Ask for the mode again once the cause is gone: 3 s of sim time after, then every
        2 s while it is refused (a restarted node takes a few rounds to be heard), 10 times;
        the last answer counts, with how long it took.

        The asks are also 1 s of wall time apart: a restarted node is heard once discovery
        has matched it, which takes wall time, and a world in sync may run 20 s of sim time
        in less (seen: a restarted supervisor not yet seeing the position controller)."""
        t0 = obs.now
        ok, reason = False, "never asked"
        asked = -math.inf
        for attempt in range(10):
            ask_at = t0 + 3.0 + 2.0 * attempt
            obs.spin_until(lambda a=ask_at: obs.now >= a, 20.0)  # type: ignore[misc]
            obs.spin_until(lambda w=asked: time.monotonic() >= w + RETRY_WALL_S, 2.0)  # type: ignore[misc]
            asked = time.monotonic()
            ok, reason = obs.ask_mode(mode)
            if ok:
                break
        what = f"mode {mode}" + (f" (after {obs.now - t0:.1f} s)" if ok else "")
        if ok:
            # Accepted is not recovered until it holds: a restarted controller dropped by the
            # world made position fall back 0.01 s after it was accepted (the soak).
            obs.spin_until(lambda: obs.mode == mode, 10.0)  # the status saying so
            until = obs.now + HOLD_S
            obs.spin_until(lambda: obs.now >= until or obs.mode != mode, 30.0)
            if obs.mode != mode:
                ok = False
                fell = obs.status[-1][2] if obs.status else ""
                reason = (
                    f"accepted, then fell back to {obs.mode or '?'} within {HOLD_S:g} s: {fell}"
                )
        rec.requests.append((what, ok, reason))

    def _inject(
        self,
        run: Run,
        fault: Fault,
        graph: Graph,
        obs: Observer,
        network: Network | None,
        rec: Record,
        thrusters: Sequence[str],
    ) -> None:
        mode = "manual" if run.mode == "manual" else run.mode
        if fault.kind in ("kill", "stop"):
            proc = graph.procs[fault.target]
            proc.send_signal(signal.SIGKILL if fault.kind == "kill" else signal.SIGSTOP)
            if fault.kind == "kill":
                obs.kills.setdefault(fault.target, []).append(time.monotonic())
            if fault.kind == "kill" and fault.target == "bag_record":
                obs.kill_wall = time.monotonic()
            _log(f"{fault.name}: {fault.kind} at {obs.now:.2f} s")
            if fault.target == "simulator":
                if fault.kind == "stop":
                    obs.spin_until(lambda: False, STOP_WALL_S)
                    proc.send_signal(signal.SIGCONT)
                else:
                    obs.spin_until(lambda: False, 5.0)
                return
            want = expect(fault)
            if fault.kind == "kill":
                t_react = rec.start + want.within + 1.0
                obs.spin_until(lambda: obs.now >= t_react, 30.0)
                proc.wait(timeout=5)
                if fault.target != "bag_record":
                    # A restarted surface computer comes up in manual: recovery is explicit.
                    manual = {"mode": "manual", "owner": "operator"}
                    graph.restart(fault.target, **(manual if fault.target == "supervisor" else {}))
            else:
                # Stopped until the world has gone on past the time-outs, or it stands still
                # (in sync it waits for the node, and its readers for its messages).
                t0, until = obs.now, obs.now + want.within + 1.0
                obs.spin_until(lambda: obs.now >= until, STOP_WALL_S * 4)
                rec.held = obs.now - t0
                proc.send_signal(signal.SIGCONT)
            if want.recover:
                self._recover(obs, rec, mode)
        elif fault.kind in ("partition", "loss", "rate"):
            assert network is not None, "network faults run in the two-hosts layout"
            if fault.kind == "partition":
                cmds = network.partition(True)
            else:
                imp = (
                    Impairments(loss=fault.amount)
                    if fault.kind == "loss"
                    else Impairments(rate_kbit=fault.amount)
                )
                cmds = network.impair(imp, netem=False)
            for cmd in cmds:
                subprocess.run(cmd, capture_output=True, check=False)
            _log(f"{fault.name}: at {obs.now:.2f} s")
            hold = fault.amount if fault.kind == "partition" else 15.0
            until = obs.now + hold
            obs.spin_until(lambda: obs.now >= until, hold * 3 + 10)
            heal = network.partition(False) if fault.kind == "partition" else network.unimpair()
            for cmd in heal:
                subprocess.run(cmd, capture_output=True, check=False)
            if expect(fault).recover:
                self._recover(obs, rec, mode)
        elif fault.kind == "value":
            if fault.target.startswith("/surface/supervisor/"):
                req = bad_request(fault.target, fault.value, mode)
                client = obs.set_mode if fault.target.endswith("set_mode") else obs.set_setpoint
                rec.requests.append(
                    (f"injected {fault.target} {fault.value}", *obs.call(client, req))
                )
            else:
                msg = bad_message(fault.target, fault.value, obs.now, thrusters, obs.body_seq + 1)
                obs.publish(fault.target, msg)
        elif fault.kind in ("blind", "stuck"):
            after = rec.start + fault.amount + 3.0
            obs.spin_until(lambda: obs.now >= after, 60.0)
            if obs.mode != mode:
                self._recover(obs, rec, mode)
            else:
                rec.requests.append((f"mode {mode} (still in force)", True, ""))
        elif fault.kind == "delay":
            pass  # the link delays everything from the start


def _rss_mib(pid: int) -> float | None:
    """The resident memory of a process (MiB), None if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _asked(fault: Fault, node: str) -> bool:
    return fault.kind == "kill" and fault.target == node


def _refusal(logs: dict[str, str], offsets: dict[str, int]) -> str:
    for name, text in logs.items():
        for line in text[offsets.get(name, 0) :].splitlines():
            if any(w in line.lower() for w in REFUSAL_WORDS):
                return f"{name}: {line.strip()[-160:]}"
    return ""


def _verdict_json(v: Verdict) -> dict[str, Any]:
    return {
        "fault": asdict(v.fault),
        "leaks": list(v.leaks),
        "react": v.react,
        "depth_lost": v.depth_lost,
        "lost": v.lost,
        "seen": v.seen,
    }


def _verdict_from_json(d: dict[str, Any]) -> Verdict:
    fault = Fault(**d["fault"])
    return Verdict(
        fault, expect(fault), tuple(d["leaks"]), d["react"], d["depth_lost"], d["lost"], d["seen"]
    )


def _run_one(spec: str, out: Path) -> int:
    d = json.loads(spec)
    run = Run(
        d["mode"],
        tuple(Fault(**f) for f in d["faults"]),
        pacing=d["pacing"],
        two_hosts=d["two_hosts"],
        window=d["window"],
    )
    verdicts = Campaign(out.parent)._run_here(run, out, network=None)
    return 0 if all(v.handled for v in verdicts) else 1


def _soak(args: argparse.Namespace) -> int:
    """The soak: one long run, then its faults, the memory of every node and the bag."""
    try:
        run = soak(args.soak, args.every)
    except ValueError as exc:
        print(f"faults.sh: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out or Path("runs") / time.strftime("soak-%Y%m%d-%H%M%S")).absolute()
    out.mkdir(parents=True, exist_ok=True)
    _log(
        f"soak: {args.soak:g} h of sim time of {run.scenario}, {len(run.faults)} faults, one "
        f"every {args.every:g} s; results in {out}"
    )
    campaign_ = Campaign(out)
    started = time.monotonic()
    try:
        verdicts = campaign_.run(run)
    except KeyboardInterrupt:
        _log(f"soak interrupted after {(time.monotonic() - started) / 60:.1f} min: no summary")
        return 130
    wall = time.monotonic() - started
    growth = _memory_growth(campaign_.memory, args.every)
    lines = [
        f"# Soak: {args.soak:g} h of sim time in {wall / 60:.1f} min of wall time",
        "",
        table(verdicts),
        "",
        "| node | RSS at the baseline MiB | at the end MiB | growth MiB |",
        "|---|---|---|---|",
    ]
    lines += [f"| {name} | {a:.1f} | {b:.1f} | {b - a:+.1f} |" for name, a, b in growth]
    lines += [
        "",
        "| topic | heard by the campaign | in the bag | heard, not in the bag |",
        "|---|---|---|---|",
    ]
    lines += [f"| {t} | {h} | {b} | {n} |" for t, (h, b, n) in campaign_.bag_counts.items()]
    worst = max((b - a for _n, a, b in growth), default=0.0)
    complete = bool(campaign_.bag_counts) and not any(
        n for _h, _b, n in campaign_.bag_counts.values()
    )
    ok = all(v.handled for v in verdicts) and worst < SOAK_MEMORY_MIB and complete
    lines += [
        "",
        f"memory: the most a node grew {worst:+.1f} MiB (limit {SOAK_MEMORY_MIB:g}); "
        f"bag complete: {'yes' if complete else 'NO'}; "
        f"{'passed' if ok else 'FAILED'}",
    ]
    text = "\n".join(lines)
    (out / "soak.md").write_text(text + "\n")
    print(text)
    return 0 if ok else 1


def _memory_growth(
    memory: dict[int, tuple[str, list[tuple[float, float]]]], baseline_after: float
) -> list[tuple[str, float, float]]:
    """(node, baseline MiB, end MiB) per process: the baseline its first sample from
    ``baseline_after`` s of sim time on (start-up and first allocations done), or, for a
    process started later (a restarted node), its first sample."""
    out = []
    for _pid, (name, samples) in sorted(memory.items(), key=lambda kv: kv[1][0]):
        if len(samples) < 2:
            continue
        later = [s for s in samples if s[0] >= baseline_after]
        base = later[0] if len(later) >= 2 and samples[0][0] < baseline_after else samples[0]
        out.append((name, base[1], samples[-1][1]))
    return out


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    # A SIGTERM (kill, a CI's stop) is a Ctrl-C: the graph stopped cleanly, the table written.
    # (Started in the background by a shell, SIGINT is ignored: kill it with SIGTERM.)
    signal.signal(signal.SIGTERM, _interrupt)
    if args.run_one:
        return _run_one(args.run_one, Path(args.out))
    if args.soak:
        return _soak(args)
    runs = [r for r in campaign(args.profile) if fnmatch.fnmatch(r.name, args.only)]
    if not runs:
        print(f"faults.sh: error: --only: no run matches {args.only!r}", file=sys.stderr)
        return 2
    if args.list:
        for r in runs:
            print(f"{r.name}  ({r.pacing}{', two hosts' if r.two_hosts else ''})")
            for f in r.faults:
                print(f"    {f.name}: {expect(f).text}")
        return 0
    out = Path(args.out or Path("runs") / time.strftime("faults-%Y%m%d-%H%M%S")).absolute()
    out.mkdir(parents=True, exist_ok=True)
    campaign_ = Campaign(out)
    started = time.monotonic()
    n_faults = sum(len(r.faults) for r in runs)
    done = 0
    interrupted = False
    for i, run in enumerate(runs, 1):
        _log(
            f"run {i}/{len(runs)} {run.name} ({len(run.faults)} faults; {done}/{n_faults} done, "
            f"{time.monotonic() - started:.0f} s)"
        )
        try:
            verdicts = campaign_.run(run)
        except (UvError, OSError) as exc:
            _log(f"{run.name}: {exc}")
            verdicts = [campaign_._failed(f, str(exc)) for f in run.faults]
        except KeyboardInterrupt:
            # The run's graph is stopped by its own cleanup; what the finished runs found stands.
            _log(
                f"interrupted in {run.name}: the table has the {done} faults of the runs before it"
            )
            interrupted = True
            break
        for v in verdicts:
            _log(
                f"  {'ok  ' if v.handled else 'LEAK'} {v.fault.name}: {v.seen}"
                + ("" if v.handled else f" -- {'; '.join(v.leaks)}")
            )
        campaign_.verdicts += verdicts
        done += len(run.faults)
    text = table(campaign_.verdicts)
    (out / "faults.md").write_text(text + "\n")
    (out / "faults.json").write_text(
        json.dumps([_verdict_json(v) for v in campaign_.verdicts], indent=1)
    )
    print(text)
    _log(
        f"{len(campaign_.verdicts)} faults in {time.monotonic() - started:.0f} s; results in {out}"
    )
    if interrupted:
        return 130
    return 0 if all(v.handled for v in campaign_.verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
