"""The console against the real supervised graph, its display driven in a real 80x24 terminal.

The graph: simulator, link, thruster_interpreter, orientation_controller (its demand remapped to
/surface/orientation/body_command) and the supervisor, running the RCV-150's yaw step at real
time. ``console status`` runs in a detached tmux session 80 columns by 24 lines; the test reads
the screen with ``capture-pane`` and checks it against what the graph publishes: sim time
advancing, the measured real-time factor, the heading the IMU reports, the heading moving to a
set point the console sent through the supervisor, a node that stops talking, the supervisor's
fallback; and that the panels' borders sit where the layout puts them (a wrapped line would
push them down). The other verbs run against the same graph: ``nodes``, ``topics`` with the
rate of /clock (one per 10 ms physics step: 100 Hz at 1x), and requests the real
supervisor accepts and refuses.
"""

from __future__ import annotations

import math
import re
import shutil
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from rich.cells import cell_len
from sensor_msgs.msg import Imu

from tests.graph.harness import LATEST, QOS, Graph, executable
from uv_msgs.msg import BottomFollowStatus, VehicleState
from uv_sim_node.core.kinematics import quaternion_to_euler

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SCENARIO = "yaw_step"  # RCV-150, orientation control, a 45 deg heading step from rest
RTF = 1.0  # the stages are bound by wall time (discovery, process starts) anyway
DURATION = 80.0  # s of sim time: more than the test needs; the test stops the graph
CLOCK_HZ = 100.0 * RTF  # one /clock per 10 ms physics step, under the 250 Hz cap
CLOCK_CAP = 250.0  # Hz of wall time (README, Timing)
# Rates relative to /vehicle/imu that hold whatever the pace: the simulator publishes these in
# the same step loop (the IMU at 50 Hz, the sonars at 10 Hz of sim time). Topics through the
# link are not compared: a starved link falls behind (38 Hz against 57 measured at load 12).
RATIO_TOPICS = {"/vehicle/imu": 1.0, "/vehicle/sonar/A": 0.2, "/vehicle/depth": 0.4}
NEW_YAW = -30.0  # deg, the console's set point
WIDTH, HEIGHT = 80, 24
# s of sim time. With the defaults (1 s, 1.5 s) a stall of the 2-core VM while six consoles
# start (at 2x real time: half a second; load average 25 with other test runs) made the
# supervisor fall back ("orientation sent no command for 1.01 s") before the test's set point;
# the fallback is tested on a real loss below.
SUPERVISOR_TIMEOUTS = ("source_timeout:=3.0", "link_timeout:=3.0")


class Terminal:
    """A detached tmux session of WIDTH x HEIGHT on its own server (never the user's tmux)."""

    def __init__(self, tmp_path: Path, command: str) -> None:
        self.socket = f"uvsim-console-test-{tmp_path.name}-{time.monotonic_ns()}"
        script = tmp_path / "terminal.sh"
        script.write_text(f'{command}\necho "console exit $?"\nsleep 60\n')
        # -u: UTF-8 whatever the locale; -f /dev/null: no user configuration.
        self._tmux("new-session", "-d", "-s", "console", "-x", str(WIDTH), "-y", str(HEIGHT),
                   f"bash {script}")  # fmt: skip

    def _tmux(self, *args: str) -> str:
        return subprocess.run(
            ["tmux", "-u", "-L", self.socket, "-f", "/dev/null", *args],
            capture_output=True, text=True, check=True, timeout=10.0,
        ).stdout  # fmt: skip

    def screen(self) -> list[str]:
        return self._tmux("capture-pane", "-p", "-t", "console").rstrip("\n").split("\n")

    def wait_for(
        self,
        graph: Graph,
        shows: Callable[[str], bool],
        timeout: float,
        what: str,
        allow_exit: tuple[str, ...] = (),
    ) -> str:
        """The screen's text once ``shows(text)``, read every 0.1 s while the graph spins."""
        end = time.monotonic() + timeout
        while True:
            text = "\n".join(self.screen())
            if shows(text):
                return text
            if time.monotonic() > end:
                raise AssertionError(f"{what} not on the screen in {timeout:g} s:\n{text}")
            graph.spin_for(0.1, allow_exit)

    def keys(self, *keys: str) -> None:
        self._tmux("send-keys", "-t", "console", *keys)

    def close(self) -> None:
        subprocess.run(["tmux", "-L", self.socket, "kill-server"], capture_output=True, check=False)


def _number(pattern: str, text: str) -> float | None:
    found = re.search(pattern, text, re.MULTILINE)
    return None if found is None else float(found.group(1))


def assert_whole_layout(lines: list[str]) -> None:
    """24 lines of at most 80 columns, the header first, every panel border where it belongs."""
    shown = "\n".join(lines)
    assert len(lines) == HEIGHT, f"{len(lines)} lines:\n{shown}"
    assert all(cell_len(line) <= WIDTH for line in lines), shown
    assert lines[0].startswith(" uv-sim console"), shown
    for row in (1, 10, 18):
        assert lines[row].startswith("╭"), f"line {row} is not a panel top:\n{shown}"
    for row in (9, 17, 23):
        assert lines[row].startswith("╰"), f"line {row} is not a panel bottom:\n{shown}"
    for row in (*range(2, 9), *range(11, 17), *range(19, 23)):
        assert lines[row].startswith("│"), f"line {row} wrapped or shifted:\n{shown}"
        assert lines[row].endswith("│"), f"line {row} wrapped or shifted:\n{shown}"


def _start_remapped(graph: Graph, exe: str, output: str, *params: str) -> None:
    """Start a controller with its /surface/body_command remapped (what run.sh does)."""
    args = [str(executable("uv_control_nodes", exe)), "--ros-args"]
    for p in (*params, "use_sim_time:=true"):
        args += ["-p", p]
    args += ["-r", f"/surface/body_command:={output}"]
    with (graph.logdir / f"{exe}.log").open("wb") as log:
        graph.procs[exe] = subprocess.Popen(
            args, stdout=log, stderr=subprocess.STDOUT, env=graph.env()
        )


def start_supervised(graph: Graph) -> None:
    """The supervised graph of docs/supervision.md for an orientation scenario."""
    params = (f"scenario:={SCENARIO}",)
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    _start_remapped(graph, "orientation_controller", "/surface/orientation/body_command", *params)
    graph.start("uv_control_nodes", "supervisor", *params, *SUPERVISOR_TIMEOUTS)
    graph.start(
        "uv_sim_node", "simulator", *params, f"realtime_factor:={RTF}", f"duration:={DURATION}",
        "wait_for_subscribers:=['/clock=4', '/sim/state=1']", "wait_for_command:=true",
        sim_time=False,
    )  # fmt: skip


_spawned: list[subprocess.Popen[str]] = []


def console(graph: Graph, *args: str) -> subprocess.Popen[str]:
    """A console verb on the graph's domain (reaped by :func:`reap` if a test fails early)."""
    proc = subprocess.Popen(
        [str(executable("uv_control_nodes", "console")), *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=graph.env(),
    )  # fmt: skip
    _spawned.append(proc)
    return proc


def _sim_at(heard: list[tuple[float, float]], wall: float) -> float:
    """The world's sim time last heard at ``wall`` (s, monotonic)."""
    return max((t for w, t in heard if w <= wall), default=0.0)


def _rate(heard: list[tuple[float, float]], since: float, until: float) -> float:
    """The world's real-time factor over the wall times ``since`` to ``until``."""
    inside = [(w, t) for w, t in heard if since <= w <= until]
    if len(inside) < 2 or inside[-1][0] <= inside[0][0]:
        return 0.0
    return (inside[-1][1] - inside[0][1]) / (inside[-1][0] - inside[0][0])


def reap() -> None:
    while _spawned:
        proc = _spawned.pop()
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


NO_TMUX = "tmux missing: a fresh scripts/setup.sh installs it, or apt-get install tmux"


@pytest.mark.skipif(shutil.which("tmux") is None, reason=NO_TMUX)
def test_console_on_the_supervised_graph(graph: Graph, tmp_path: Path) -> None:
    """Every verb against the real graph; the live display in tmux follows what it publishes."""
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    # (wall s, sim s) as the world's states came: what the console is to show, the world's own
    # pace (realtime pacing: a loaded machine's world slips and catches up).
    heard: list[tuple[float, float]] = []
    graph.observer().create_subscription(
        VehicleState, "/sim/state",
        lambda m: heard.append((time.monotonic(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)),  # noqa: E501
        QOS,
    )  # fmt: skip
    imu: list[Imu] = []
    graph.observer().create_subscription(Imu, "/surface/imu", imu.append, LATEST)
    began = time.monotonic()
    phases: dict[str, float] = {}
    mark = lambda name: phases.setdefault(name, round(time.monotonic() - began, 1))  # noqa: E731
    start_supervised(graph)
    t_sim = lambda: states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9  # noqa: E731
    assert graph.spin_until(lambda: bool(states) and t_sim() > 0.5, 30.0), "the graph did not run"
    mark("graph running")

    exe = executable("uv_control_nodes", "console")
    env = graph.env()
    term = Terminal(
        tmp_path,
        f"ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
        f"{exe} status --refresh 5 --stale-after 1",
    )
    try:
        verbs = {
            # 4 s: one node's name (the supervisor's, twice) came 1.4 s and more than 3 s
            # after its services were already answering, with the VM at a load of 12.
            "nodes": console(graph, "nodes", "--wait", "4"),
            "topics": console(graph, "topics", "--wait", "4", "--window", "1.5"),
            "mode": console(graph, "mode", "orientation"),
            "refused_mode": console(graph, "mode", "bottom-follow"),
            "refused_set": console(graph, "set", "position", "1", "2", "3"),
        }
        graph.spin_until(lambda: all(p.poll() is not None for p in verbs.values()), 30.0)
        out = {k: (p.returncode, *p.communicate(timeout=5.0)) for k, p in verbs.items()}
        _check_verbs(out)
        mark("verbs answered")

        term.wait_for(
            graph, lambda text: "mode   orientation" in text and "hdg 0" in text, 15.0,
            "the orientation mode and a heading",
        )  # fmt: skip
        mark("display up")
        first = term.screen()
        wall0 = time.monotonic()
        graph.spin_for(1.5)
        second = term.screen()
        wall1 = time.monotonic()
        for lines in (first, second):
            assert_whole_layout(lines)
        text0, text1 = "\n".join(first), "\n".join(second)
        sim0, sim1 = _number(r"sim (\d+\.\d+) s", text0), _number(r"sim (\d+\.\d+) s", text1)
        assert sim0 is not None, text0
        assert sim1 is not None, text1
        # The screen follows the world, whatever its pace: its sim time moved as the world's
        # did over the same wall time, within a refresh (0.2 s) at either end; its RTF is the
        # world's over the console's 2 s window.
        world = _sim_at(heard, wall1) - _sim_at(heard, wall0)
        pace = _rate(heard, wall1 - 2.0, wall1)
        slack = 2 * 0.2 * max(1.0, pace) + 0.1
        assert abs((sim1 - sim0) - world) <= slack, (
            f"sim time on screen moved {sim1 - sim0:.2f} s, the world {world:.2f} s:\n{text1}"
        )
        assert world > 0.3 * RTF * (wall1 - wall0), f"the world stood still ({world:.2f} s)"
        shown_rtf = _number(r"RTF (\d+\.\d+)x", text1)
        assert shown_rtf is not None, text1
        assert abs(shown_rtf - pace) < 0.35 * max(1.0, pace), f"world {pace:.2f}x:\n{text1}"
        q = imu[-1].orientation
        yaw = math.degrees(quaternion_to_euler([q.x, q.y, q.z, q.w])[2])
        on_screen = _number(r"yaw\s+([+-]\d+\.\d)°", text1)
        assert on_screen is not None, text1
        assert abs(on_screen - yaw) < 3.0, f"yaw {yaw:.1f}:\n{text1}"
        for shown in ("rcv150", "mode   orientation", "tether", "ACTIVE", "port_aft"):
            assert shown in text1, f"{shown!r} not on the screen:\n{text1}"
        assert "stopped talking" not in text1, text1

        mark("display checked")
        answer = console(graph, "set", "orientation", "0", "0", f"{NEW_YAW:g}")
        graph.spin_until(lambda: answer.poll() is not None, 20.0)
        said = answer.communicate()
        assert answer.returncode == 0, said
        assert "accepted set orientation" in said[0], said

        def turned(text: str) -> bool:
            value = _number(r"yaw\s+([+-]\d+\.\d)°", text)
            return value is not None and value < 0.0

        turning = term.wait_for(graph, turned, 15.0, "a yaw below 0 deg")
        mark("turned on screen")
        assert f"{NEW_YAW:+.1f}°" in turning, f"the set point is not shown:\n{turning}"
        assert f"set {NEW_YAW % 360.0:05.1f}°" in turning, turning

        graph.procs["link"].send_signal(signal.SIGINT)  # the link stops talking

        def fell_back(text: str) -> bool:
            silent = "link stopped talking" in text or "stopped talking: link" in text
            return silent and "mode   manual" in text

        fallen = term.wait_for(graph, fell_back, 10.0, "the silent link, manual", ("link",))
        mark("fallback on screen")
        print(fallen)
        assert_whole_layout(fallen.split("\n"))
        # The reason: "link lost: ..." or "silent: orientation ..." (its IMU came by the link).
        assert re.search(r"fell   (link lost|silent)", fallen), fallen

        term.keys("C-c")
        term.wait_for(graph, lambda text: "console exit 0" in text, 5.0, "exit 0", ("link",))
        mark("Ctrl-C")
    finally:
        term.close()
        reap()
        print(f"phases (wall s from the start): {phases}")
    assert graph.procs["link"].wait(timeout=10.0) == 0, graph.log("link")


def _check_verbs(out: dict[str, tuple[int, str, str]]) -> None:
    code, nodes, err = out["nodes"]
    assert code == 0, err
    for name in ("simulator", "link", "thruster_interpreter", "orientation_controller",
                 "supervisor"):  # fmt: skip
        assert f"/{name}\n" in nodes + "\n", f"{name} not listed:\n{nodes}"
    code, topics, err = out["topics"]
    assert code == 0, err
    clock = _number(r"^/clock\s+rosgraph_msgs/msg/Clock\s+1\s+\d+\s+(\d+\.\d) Hz", topics)
    assert clock is not None, topics
    # Nominal 100 Hz; a simulator catching up after a stall of the VM runs faster, up to the
    # 250 Hz cap of /clock (254 Hz was measured over 1.5 s at 2x under load), or falls behind.
    assert 0.5 * CLOCK_HZ < clock < 1.05 * CLOCK_CAP, f"/clock at {clock} Hz:\n{topics}"
    rate = {t: _number(rf"^{t}\s.*\s(\d+\.\d) Hz$", topics) for t in RATIO_TOPICS}
    assert all(v is not None for v in rate.values()), topics
    imu = rate["/vehicle/imu"]
    assert imu is not None
    for name, ratio in RATIO_TOPICS.items():
        value = rate[name]
        assert value is not None
        assert value == pytest.approx(ratio * imu, rel=0.25), f"{name}: {value} Hz:\n{topics}"
    relayed = _number(r"^/surface/imu\s.*\s(\d+\.\d) Hz$", topics)
    assert relayed is not None, topics
    assert relayed > 0.2 * imu, f"the link's IMU at {relayed} Hz:\n{topics}"
    assert "/surface/supervisor/status" in topics, topics
    code, said, err = out["mode"]
    assert code == 0, said + err
    # "already in orientation", or "holding the current attitude" after a fallback of a stall
    assert "accepted mode orientation: " in said, said
    assert "(mode in force: orientation)" in said, said
    code, said, err = out["refused_mode"]
    assert code == 1, said + err
    # The supervisor's reason, whatever its words: here no bottom follower publishes.
    assert re.search(r"^refused mode bottom_follow: (?=\S).*bottom_follow", said, re.M), said
    code, said, err = out["refused_set"]
    assert code == 1, said + err
    # "position is not in force (mode orientation): ask for the mode first"
    refusal = r"^refused set position \[1\.0, 2\.0, 3\.0\]: (?=\S).*position"
    assert re.search(refusal, said, re.M), said


BF_SCENARIO = "bottom_follow_slope"  # RCV-150 3 m over a level bottom at 30 m for x 10..40 m
BF_DISTANCE = 2.5  # m, the console's set distance (the scenario's is 3 m)
BF_SPEED = 0.4  # m/s


def test_console_shows_bottom_following(graph: Graph) -> None:
    """Bottom following: a set point through the supervisor, the status line, the altitude.

    The altitude on the screen comes from the downward sonars C and D (range + their 0.55 m
    below the body origin, the vehicle file's numbers) and must match the true altitude of the
    body origin on /sim/state over the level bottom; the terrain type and the clearance must be
    the bottom follower's own (uv_msgs/BottomFollowStatus). ``status --once`` prints the frame.
    """
    states: list[VehicleState] = graph.collect(VehicleState, "/sim/state")
    bf: list[BottomFollowStatus] = graph.collect(
        BottomFollowStatus, "/surface/bottom_follow/status"
    )
    params = (f"scenario:={BF_SCENARIO}",)
    graph.start("uv_sim_node", "link", *params)
    graph.start("uv_control_nodes", "thruster_interpreter", *params)
    _start_remapped(graph, "bottom_follower", "/surface/bottom_follow/body_command", *params)
    graph.start("uv_control_nodes", "supervisor", *params, *SUPERVISOR_TIMEOUTS)
    graph.start(
        "uv_sim_node", "simulator", *params, f"realtime_factor:={2 * RTF}", "duration:=60.0",
        "wait_for_subscribers:=['/clock=4', '/sim/state=1']", "wait_for_command:=true",
        sim_time=False,
    )  # fmt: skip
    t_sim = lambda: states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9  # noqa: E731
    assert graph.spin_until(lambda: bool(states) and t_sim() > 1.0 and bool(bf), 30.0), "no run"
    try:
        answer = console(graph, "set", "bottom-follow", f"{BF_DISTANCE}", f"{BF_SPEED}")
        graph.spin_until(lambda: answer.poll() is not None, 20.0)
        said = answer.communicate()
        assert answer.returncode == 0, said
        assert "accepted set bottom_follow [2.5, 0.4]" in said[0], said
        taken = lambda: bf[-1].distance_setpoint == BF_DISTANCE  # noqa: E731
        assert graph.spin_until(taken, 10.0), bf[-1]
        # 4 s: at a load of 10 the link's topics were not all matched after 2.5 s.
        frame = console(graph, "status", "--once", "4")
        graph.spin_until(lambda: frame.poll() is not None, 20.0)
        out, err = frame.communicate()
    finally:
        reap()
    assert frame.returncode == 0, err
    truth, status = states[-1], bf[-1]
    print(out)
    assert "mode   bottom_follow" in out, out
    assert f"bottom-follow: type {status.terrain_type} (" in out, out
    clearance = _number(r"clearance (\d+\.\d+)/2\.50 m", out)
    assert clearance is not None, out
    assert clearance == pytest.approx(status.clearance, abs=0.15), status
    assert f"/{BF_SPEED:.2f} m/s" in out, out
    altitude = _number(r"alt\s+(\d+\.\d+) m", out)
    assert altitude is not None, out
    # The frame is drawn as the process ends; the vehicle moves ~0.1 m/s vertically meanwhile.
    print(f"altitude on the screen {altitude:.2f} m, true {truth.altitude:.3f} m")
    assert altitude == pytest.approx(truth.altitude, abs=0.15), f"truth {truth.altitude:.2f} m"
    for name in ("A", "B", "C", "D"):
        assert f" {name} " in out, out
