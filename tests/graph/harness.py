"""Start real node processes over DDS, isolated per test, and watch them from the test.

Every graph gets its own ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, so tests
never hear each other (or a user's graph).
"""

from __future__ import annotations

import atexit
import os
import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Empty

from uv_control_nodes.core.graph_plan import GraphPlan
from uv_sim_node.core.domains import next_domain, release_domain

__all__ = ["Graph", "executable", "graph_fixture", "isolated_env", "next_domain"]

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "ros_ws" / "install"
QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
)
LATEST = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE
)
GATE = "/test/gate"
"""A topic the test subscribes to when it is ready to hear the run (see Graph.open_gate)."""
_live: list[subprocess.Popen[bytes]] = []


@atexit.register
def _kill_leftovers() -> None:
    for proc in _live:
        if proc.poll() is None:
            proc.kill()


def isolated_env() -> dict[str, str]:
    """This process's environment on a domain of its own, discovery on this host only (for a
    run.sh or any process the test starts outside a :class:`Graph`)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def executable(pkg: str, exe: str) -> Path:
    """The installed executable, what `ros2 run PKG EXE` runs."""
    path = INSTALL / pkg / "lib" / pkg / exe
    if not path.exists():
        raise FileNotFoundError(f"{path} missing: run scripts/setup.sh")
    return path


@dataclass
class Graph:
    """Node processes of one test, plus an in-test rclpy node on the same domain."""

    domain: int
    logdir: Path
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    context: Context | None = None
    node: Node | None = None
    executor: SingleThreadedExecutor | None = None
    subs: list[Any] = field(default_factory=list)

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(self.domain)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        env["PYTHONUNBUFFERED"] = "1"
        return env

    def start(
        self, pkg: str, exe: str, *params: str, sim_time: bool = True, remaps: tuple[str, ...] = ()
    ) -> None:
        """Start ``exe`` with ``-p`` parameters (``name:=value``) and ``-r`` remappings."""
        args = [str(executable(pkg, exe)), "--ros-args"]
        for p in params:
            args += ["-p", p]
        if sim_time:
            args += ["-p", "use_sim_time:=true"]
        for r in remaps:
            args += ["-r", r]
        with (self.logdir / f"{exe}.log").open("wb") as log:
            self.procs[exe] = subprocess.Popen(
                args, stdout=log, stderr=subprocess.STDOUT, env=self.env()
            )
        _live.append(self.procs[exe])

    def start_closed_loop(
        self,
        scenario: Path | str,
        controller: str,
        *,
        rtf: float = 1.0,
        duration: float | None = None,
        pacing: str = "sync",
    ) -> None:
        """The vehicle graph with a surface controller (no supervisor), the world held until
        all listen.

        Starts link, thruster_interpreter and ``controller``, then the simulator. In ``sync``
        pacing (the default: the answer does not depend on the machine's load) the world waits
        for every participant, and ``rtf`` is a ceiling (0: none); in ``realtime`` it waits
        for their /clock subscriptions and the first command. Either way it waits for the
        observer's gate (:meth:`open_gate`): every topic the test collects is heard from t = 0.
        """
        params = (f"scenario:={scenario}", f"pacing:={pacing}")
        self.start("uv_sim_node", "link", *params)
        self.start("uv_control_nodes", "thruster_interpreter", *params)
        self.start("uv_control_nodes", controller, *params)
        extra = () if duration is None else (f"duration:={duration}",)
        if pacing == "sync":
            who = ["link/up", "link/down", "thruster_interpreter", controller]
            waits = (
                f"wait_for_subscribers:=['{GATE}=1']",
                "sync_participants:=[" + ", ".join(f"'{w}'" for w in who) + "]",
            )
        else:
            waits = (f"wait_for_subscribers:=['/clock=3', '{GATE}=1']", "wait_for_command:=true")
        self.start(
            "uv_sim_node", "simulator", *params, f"realtime_factor:={rtf}", *extra, *waits,
            sim_time=False,
        )  # fmt: skip
        self.open_gate()

    def open_gate(self, timeout: float = 60.0) -> None:
        """Let the world start (it waits for a subscriber on :data:`GATE`) once every
        subscription the test has collected is matched to its publisher: a topic heard only
        after the world started would miss its first messages, more of them the faster the
        world runs (seen: a status count short at 3x)."""
        node = self.observer()
        subs = self.subs
        matched = lambda: all(s.get_publisher_count() > 0 for s in subs)  # noqa: E731
        if not self.spin_until(matched, timeout):
            missing = [s.topic_name for s in subs if s.get_publisher_count() == 0]
            raise AssertionError(f"no publisher matched the test's subscriptions {missing}")
        node.create_subscription(Empty, GATE, lambda _msg: None, 1)

    def start_plan(self, plan: GraphPlan, extra: dict[str, tuple[str, ...]] | None = None) -> None:
        """Start run.sh's graph for a scenario (uv_control_nodes.core.graph_plan), in order;
        ``extra``: more ``name:=value`` parameters per executable."""
        for n in plan.nodes:
            more = (extra or {}).get(n.executable, ())
            self.start(
                n.package, n.executable, *(f"{k}:={v}" for k, v in n.params), *more,
                sim_time=n.sim_time, remaps=tuple(f"{a}:={b}" for a, b in n.remaps),
            )  # fmt: skip

    def observer(self) -> Node:
        """The in-test node (created once)."""
        if self.node is None:
            self.context = Context()
            rclpy.init(context=self.context, domain_id=self.domain)
            self.node = rclpy.create_node("test_observer", context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        return self.node

    def collect(self, msg_type: Any, topic: str) -> list[Any]:
        """Subscribe and return the list the messages are appended to."""
        got: list[Any] = []
        self.subs.append(self.observer().create_subscription(msg_type, topic, got.append, QOS))
        return got

    def spin_until(
        self, predicate: Callable[[], bool], timeout: float, allow_exit: tuple[str, ...] = ()
    ) -> bool:
        """Spin the in-test node until ``predicate()`` or ``timeout`` (s, wall).

        Raises AssertionError as soon as a node that is not in ``allow_exit`` has exited.
        """
        assert self.executor is not None
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if predicate():
                return True
            self.check_alive(allow_exit)
        return predicate()

    def spin_for(self, seconds: float, allow_exit: tuple[str, ...] = ()) -> None:
        self.spin_until(lambda: False, seconds, allow_exit)

    def check_alive(self, allow: tuple[str, ...] = ()) -> None:
        for name, proc in self.procs.items():
            if name not in allow and proc.poll() is not None:
                raise AssertionError(
                    f"{name} died with code {proc.returncode}:\n{self.log(name)[-3000:]}"
                )

    def log(self, name: str) -> str:
        path = self.logdir / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def stop(self) -> dict[str, int]:
        """SIGINT every process; return the exit codes (killing any that hang)."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        codes: dict[str, int] = {}
        for name, proc in self.procs.items():
            try:
                codes[name] = proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                codes[name] = -9
        if self.node is not None:
            self.node.destroy_node()
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)
        return codes


def graph_fixture(tmp_path: Path) -> Iterator[Graph]:
    """Body of the ``graph`` fixture: stops everything and checks clean exits."""
    graph = Graph(domain=next_domain(), logdir=tmp_path)
    try:
        yield graph
    finally:
        codes = graph.stop()
        release_domain(graph.domain)
    # -SIGALRM: stopped cleanly, and the middleware's teardown hung past the node's 1 s alarm
    # (uv_sim_node.nodes.shell.run_node); a Fast DDS fault, not the node's.
    hung = [n for n, c in codes.items() if c == -signal.SIGALRM]
    if hung:
        print(f"DDS teardown cut off by the alarm: {hung}")
    bad = {n: c for n, c in codes.items() if c not in (0, -signal.SIGALRM)}
    assert not bad, f"nodes did not exit cleanly: {bad}\n" + "\n".join(
        f"--- {n}\n{graph.log(n)[-2000:]}" for n in bad
    )
