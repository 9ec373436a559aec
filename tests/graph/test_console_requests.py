"""console's request verbs against a stand-in supervisor, every verb with no graph at all, and
the display of what a stand-in node publishes (ALVIN's autopilot, a steerable sonar).

The stand-in is the test's own node offering /surface/supervisor/set_mode and set_setpoint: it
records what arrives (so the test sees the console's degrees become radians) and accepts or
refuses by a rule of its own, whose reason the console must print. The real supervisor is in
test_console_graph.py.
"""

from __future__ import annotations

import math
import os
import subprocess
import time
from typing import Any

import pytest
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from tests.graph.harness import LATEST, QOS, ROOT, Graph, executable, next_domain
from uv_msgs.msg import AutopilotStatus, SonarPing
from uv_msgs.srv import SetMode, SetSetpoint

pytestmark = pytest.mark.ros


def console(env: dict[str, str], *args: str) -> subprocess.Popen[str]:
    """The installed console with ``args``, on ``env``'s domain."""
    return subprocess.Popen(
        [str(executable("uv_control_nodes", "console")), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip


def finish(graph: Graph, proc: subprocess.Popen[str], timeout: float = 20.0) -> tuple[int, str]:
    """Serve the stand-in while the console runs; its exit code and everything it printed."""
    graph.spin_until(lambda: proc.poll() is not None, timeout)
    out, err = proc.communicate(timeout=5.0)
    return proc.returncode, out + err


class StandIn:
    """A supervisor that accepts modes it knows as available and set points with z >= 0."""

    def __init__(self, graph: Graph) -> None:
        self.got: list[tuple[str, str, list[float], str]] = []
        node = graph.observer()
        node.create_service(SetMode, "/surface/supervisor/set_mode", self.set_mode)
        node.create_service(SetSetpoint, "/surface/supervisor/set_setpoint", self.set_setpoint)

    def set_mode(self, request: Any, response: Any) -> Any:
        self.got.append(("mode", request.mode, [], request.requester))
        response.accepted = request.mode in ("manual", "orientation")
        response.reason = "ok" if response.accepted else f"{request.mode} is not available here"
        response.mode = request.mode if response.accepted else "manual"
        return response

    def set_setpoint(self, request: Any, response: Any) -> Any:
        values = [float(v) for v in request.values]
        self.got.append(("set", request.mode, values, request.requester))
        bad = request.mode == "position" and values[2] < 0.0
        response.accepted = not bad
        response.reason = f"z = {values[2]!r} m refused: must be >= 0" if bad else ""
        return response


def test_requests_accepted_and_refused(graph: Graph) -> None:
    """Accepted: exit 0 and the answer; refused: exit 1 and the reason; SI values arrive."""
    stand_in = StandIn(graph)
    env = graph.env()
    cases = [
        (["mode", "orientation"], 0, "accepted mode orientation: ok (mode in force: orientation)"),
        (["mode", "bottom-follow"], 1, "refused mode bottom_follow: bottom_follow is not avail"),
        (["set", "orientation", "10", "-5", "90"], 0, "accepted set orientation"),
        (["set", "position", "1", "2", "-3"], 1, "refused set position [1.0, 2.0, -3.0]: z = -3.0"),
        (["set", "bottom-follow", "2", "0.5", "--requester", "test"], 0, "accepted"),
    ]  # fmt: skip
    procs = [console(env, *args) for args, _, _ in cases]  # at once: each waits on discovery
    graph.spin_until(lambda: all(p.poll() is not None for p in procs), 30.0)
    for (args, code, said), proc in zip(cases, procs, strict=True):
        out, err = proc.communicate(timeout=5.0)
        assert proc.returncode == code, f"{args}: exit {proc.returncode}, not {code}:\n{out}{err}"
        assert said in out, f"{args}: {said!r} not on stdout:\n{out}{err}"
    got = {(g[0], g[1]): (g[2], g[3]) for g in stand_in.got}
    assert sorted(got) == sorted(
        [("mode", "orientation"), ("mode", "bottom_follow"), ("set", "orientation"),
         ("set", "position"), ("set", "bottom_follow")]
    )  # fmt: skip
    radians = [math.radians(10.0), math.radians(-5.0), math.radians(90.0)]
    assert got["set", "orientation"][0] == pytest.approx(radians, abs=1e-12), "deg not sent as rad"
    assert got["set", "position"][0] == [1.0, 2.0, -3.0]
    assert got["set", "bottom_follow"] == ([2.0, 0.5], "test")
    assert got["mode", "orientation"][1] == "console"


def test_every_verb_says_the_graph_is_not_running() -> None:
    """On an empty domain: requests (also by scripts/console.sh), nodes and topics exit 3 naming
    the domain; status says so."""
    domain = next_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    procs = {
        "mode": console(env, "mode", "manual", "--timeout", "1"),
        "set": console(env, "set", "orientation", "0", "0", "10", "--timeout", "1"),
        "nodes": console(env, "nodes", "--wait", "1"),
        "topics": console(env, "topics", "--wait", "1", "--window", "0.5"),
        "status": console(env, "status", "--once", "2.5"),
        "script": subprocess.Popen(
            ["bash", str(ROOT / "scripts" / "console.sh"), "mode", "manual", "--timeout", "1"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        ),
    }
    start = time.monotonic()
    results = {name: (p.wait(timeout=30.0), p.communicate()) for name, p in procs.items()}
    elapsed = time.monotonic() - start
    for name in ("mode", "set", "nodes", "topics", "script"):
        code, (out, err) = results[name]
        assert code == 3, f"{name}: exit {code}\n{out}{err}"
        assert "the graph is not running" in err, f"{name}: {err!r}"
        assert f"ROS_DOMAIN_ID={domain}" in err, err
        assert len(err.strip().splitlines()) == 1, f"{name}: not one line: {err!r}"
    assert "no supervisor offers /surface/supervisor/set_mode" in results["mode"][1][1]
    code, (out, err) = results["status"]
    assert code == 0, err
    flat = " ".join(out.split())
    assert f"The graph is not running: no /clock and no nodes on ROS_DOMAIN_ID={domain}" in flat
    assert elapsed < 15.0, f"the verbs took {elapsed:.1f} s to give up"


def test_no_answer_and_no_supervisor_are_not_refusals(graph: Graph) -> None:
    """Exit 3, not 1 (nothing was refused): a set_mode that never answers, and a graph (the
    test node) without set_setpoint, whose line names the nodes that are there."""
    never: Future = Future()

    async def hang(request: Any, response: Any) -> Any:
        await never
        return response

    graph.observer().create_service(SetMode, "/surface/supervisor/set_mode", hang)
    # 6 s: the console must have discovered the test node by the time it gives up (1.5 s was
    # not always enough with other graph tests running, 3 s once in a whole-suite run).
    env = graph.env()
    hanging = console(env, "mode", "manual", "--timeout", "6")
    absent = console(env, "set", "orientation", "0", "0", "10", "--timeout", "6")
    code, text = finish(graph, hanging)
    assert code == 3, text
    assert "does not answer" in text, text
    code, text = finish(graph, absent)
    assert code == 3, text
    assert "no supervisor offers /surface/supervisor/set_setpoint" in text, text
    # The console names the nodes it sees; a node's name comes by its own discovery message,
    # which on a loaded VM came more than 3 s after its services (then the line says "the graph
    # is not running", as for an empty domain).
    if "in the graph" in text:
        assert "test_observer" in text, text
    else:
        assert "the graph is not running" in text, text


def test_status_shows_the_autopilot_and_a_steerable_sonar(graph: Graph) -> None:
    """ALVIN's status and a sonar ping as the test node publishes them, in a ``--once`` frame."""
    node = graph.observer()
    pub_clock = node.create_publisher(Clock, "/clock", LATEST)
    pub_status = node.create_publisher(AutopilotStatus, "/surface/alvin_autopilot/status", QOS)
    pub_ping = node.create_publisher(SonarPing, "/surface/sonar_ping/track", QOS)
    status = AutopilotStatus()
    status.slope, status.track_range, status.wanted_range = math.radians(-12.5), 9.84, 10.0
    status.track_valid, status.vertical_command = True, 1
    ping = SonarPing()
    ping.sonar, ping.angle, ping.range, ping.max_range = "track", math.radians(-30.0), 9.8, 60.0
    ping.valid = ping.trusted = True
    frame = console(graph.env(), "status", "--once", "4", "--vehicle", "alvin")
    t = 0.0
    while frame.poll() is None:
        t += 0.1
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = int(t), int((t % 1.0) * 1e9)
        pub_clock.publish(clock)
        pub_status.publish(status)
        pub_ping.publish(ping)
        graph.spin_for(0.1)
    out, err = frame.communicate()
    assert frame.returncode == 0, err
    for shown in ("ALVIN: slope estimate -12.5°", "track 9.8/10.0 m", "vertical down",
                  "sonar track 9.80@-30°", "| alvin |"):  # fmt: skip
        assert shown in out, f"{shown!r} not in the frame:\n{out}"
