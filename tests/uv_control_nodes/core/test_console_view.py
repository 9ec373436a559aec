"""The console display rendered by rich into an 80x24 terminal: values shown, nothing overflows."""

from __future__ import annotations

import math

import pytest
from rich.cells import cell_len
from rich.console import Console, RenderableType

from uv_control_nodes.core.console_view import (
    BAR_WIDTH,
    AlvinView,
    BottomFollowView,
    ControllerView,
    InterpreterView,
    LinkView,
    Snapshot,
    SonarView,
    SupervisorView,
    TalkerView,
    ThrusterView,
    compass,
    compass_bearing,
    render,
    stopped_talking,
    thruster_bars,
)

WIDTH, HEIGHT = 80, 24


def _screen(renderable: RenderableType, width: int = WIDTH, height: int = HEIGHT) -> list[str]:
    console = Console(record=True, width=width, height=height, color_system=None)
    console.print(renderable)
    return console.export_text().rstrip("\n").split("\n")


def _assert_fits(lines: list[str], width: int = WIDTH, height: int = HEIGHT) -> None:
    assert len(lines) == height, f"{len(lines)} lines, not {height}:\n" + "\n".join(lines)
    wide = [line for line in lines if cell_len(line) > width]
    assert not wide, f"lines wider than {width}: {wide}"


def _full() -> Snapshot:
    return Snapshot(
        domain="42",
        wall_clock="23:45:01 UTC",
        uptime=10.0,
        graph_nodes=("link", "simulator", "supervisor"),
        sim_time=12.345,
        clock_age=0.01,
        rtf=0.98,
        vehicle="rcv150",
        supervisor=SupervisorView(
            "orientation",
            "console",
            ("manual", "orientation", "position"),
            "operator",
            5.25,
            "mode orientation by console: accepted",
            ("orientation",),
            True,
        ),
        attitude=(math.radians(1.5), math.radians(-2.0), math.radians(45.0)),
        yaw_rate=math.radians(3.0),
        orientation=ControllerView(
            "orientation", (("roll", 0.0), ("pitch", 0.0), ("yaw", math.radians(60.0)))
        ),
        position=ControllerView("position", (("x", 3.0), ("y", -1.0), ("z", 10.0))),
        position_fix=(1.23, -0.5, 10.0),
        depth=10.02,
        altitude=4.45,
        thrusters=(
            ThrusterView("port_aft", 0.58, 800.0),
            ThrusterView("starboard_aft", -0.3, -400.0),
            ThrusterView("port_vertrans", 1.0, 300.0),
            ThrusterView("starboard_vertrans", 0.0, 0.0),
        ),
        interpreter=InterpreterView("ACTIVE"),
        link=LinkView("acoustic", 0.522, 780.0, (0, 3), (1, 0), (0, 2)),
        sonars=(
            SonarView("A", 12.3, True),
            SonarView("B", 30.0, False),
            SonarView("C", 3.9, True),
            SonarView("D", 3.91, True),
        ),
        bottom_follow=BottomFollowView(2, 3.9, 4.0, 0.48, 0.5),
        talkers=(
            TalkerView("simulator", "/clock", 0.01, True),
            TalkerView("link", "/link/status", 4.2, False),
            TalkerView("supervisor", "/surface/supervisor/status", 0.3, True),
        ),
    )


def test_every_value_appears_in_80x24() -> None:
    """The full snapshot's values are on the screen, which is 24 lines of at most 80 columns."""
    lines = _screen(render(_full()))
    _assert_fits(lines)
    text = "\n".join(lines)
    for shown in (
        "domain 42", "sim 12.35 s", "RTF 0.98x", "rcv150",  # header
        "orientation", "console", "operator @5.2s",  # mode panel
        "last request: mode orientation by console: accepted",
        "+1.5°", "-2.0°", "+45.0°", "+60.0°", "10.02 m", "10.00 m", "4.45 m",
        "+1.2,-0.5", "+3.0,-1.0",  # attitude against set points
        "hdg 045.0°", "r +3.0°/s", "set 060.0°",  # compass
        "+58%", "-30%", "+100%", "+0%",  # thrusters
        "acoustic 0.522 s 780 m", "↓0 ↑3", "↓1 ↑0 drop ↓0 ↑2", "ACTIVE",  # link
        "A 12.3", "B --", "C 3.90", "D 3.91",  # sonars
        "bottom-follow: type 2 (-45..45°) clearance 3.90/4.00 m speed 0.48/0.50 m/s",
        "link stopped talking 4.2 s ago (/link/status; gone from the graph)",
    ):  # fmt: skip
        assert shown in text, f"{shown!r} not on the screen:\n{text}"
    assert "supervisor stopped" not in text, "a node that talks was called silent"


def test_panels_are_whole_at_80x24() -> None:
    """Header on the first line, the panels' corners where the layout puts them, no wrapping."""
    lines = _screen(render(_full()))
    assert lines[0].startswith(" uv-sim console")
    for row in (1, 10, 18):  # tops of the three bands of panels
        assert lines[row].startswith("╭"), lines[row]
        assert lines[row].rstrip().endswith("╮"), lines[row]
    for row in (9, 17, 23):
        assert lines[row].startswith("╰"), lines[row]
        assert lines[row].rstrip().endswith("╯"), lines[row]
    for row in range(2, 9):
        assert lines[row].startswith("│"), lines[row]
        assert lines[row].rstrip().endswith("│"), lines[row]
        assert cell_len(lines[row].rstrip()) == WIDTH, lines[row]


def test_layout_survives_missing_data() -> None:
    """Only a few nodes and nothing else: every panel says what is missing; still 80x24."""
    snap = Snapshot(domain="5", uptime=10.0, graph_nodes=("link",))
    lines = _screen(render(snap))
    _assert_fits(lines)
    text = "\n".join(lines)
    for shown in (
        "sim --", "no supervisor status", "no /vehicle/thruster_command yet", "no /link/status",
        "hdg --", "no /clock: the simulator is not running (nodes seen: link)",
    ):  # fmt: skip
        assert shown in text, f"{shown!r} not on the screen:\n{text}"


def test_no_graph_says_so_plainly() -> None:
    """No /clock and no nodes: the screen says the graph is not running, naming the domain."""
    lines = _screen(render(Snapshot(domain="17", uptime=3.0)))
    _assert_fits(lines)
    text = " ".join(line.strip("┃ ") for line in lines)
    assert "The graph is not running: no /clock and no nodes on ROS_DOMAIN_ID=17" in text
    assert "thrusters" not in text, "the normal panels are drawn over no graph"
    early = " ".join(_screen(render(Snapshot(domain="17", uptime=0.5))))
    assert "Listening for the graph on ROS_DOMAIN_ID=17" in early, "no grace for discovery"
    assert "not running" not in early, early


def test_long_and_many_things_are_cut_not_wrapped() -> None:
    """Long reasons, long names, six thrusters and many silent nodes still fit 80x24."""
    long = "because " * 40
    snap = Snapshot(
        domain="1",
        uptime=100.0,
        graph_nodes=tuple(f"node{i}" for i in range(30)),
        sim_time=123456.789,
        rtf=12.5,
        supervisor=SupervisorView("bottom_follow", long, ("manual",) * 8, long, 1.0, long),
        orientation=ControllerView("orientation", (), trouble=True, reason=long),
        position=ControllerView("position", (), trouble=True, reason="z refused"),
        interpreter=InterpreterView("WATCHDOG", "no command for 0.5 s"),
        thrusters=tuple(ThrusterView(f"thruster_with_a_long_name_{i}", 2.0, 1e6) for i in range(6)),
        sonars=tuple(SonarView(f"S{i}", 1.0, True) for i in range(8)),
        talkers=tuple(TalkerView(f"node{i}", f"/topic{i}", 50.0, False) for i in range(12)),
    )
    lines = _screen(render(snap))
    _assert_fits(lines)
    text = "\n".join(lines)
    assert "stopped talking: node0 50s, node1 50s" in text, "the silences are not merged"
    assert "... and 3 more" in text, "hidden warnings are not counted"
    assert "+200%" in text, "an over-limit demand is not shown as such"


def test_a_taller_terminal_gets_the_room() -> None:
    """At 100x40 the layout fills the screen and shows warnings a 24-line one would cut."""
    talkers = tuple(TalkerView(f"node{i}", f"/t{i}", 9.0, True) for i in range(10))
    snap = Snapshot(domain="1", uptime=20.0, graph_nodes=("a",), sim_time=1.0, talkers=talkers)
    lines = _screen(render(snap, height=40), width=100, height=40)
    _assert_fits(lines, 100, 40)
    assert all(f"node{i} stopped talking" in "\n".join(lines) for i in range(10))


def test_alvin_line_shows_the_slope_estimate_in_degrees() -> None:
    """ALVIN's status: slope (rad) in degrees, the track sonar against its wanted range."""
    alvin = AlvinView(math.radians(-12.5), 9.84, 10.0, True, 1)
    snap = Snapshot(domain="1", uptime=1.0, graph_nodes=("alvin_autopilot",), alvin=alvin)
    text = "\n".join(_screen(render(snap)))
    for shown in ("slope estimate -12.5°", "track 9.8/10.0 m", "vertical down"):
        assert shown in text, text


def _tip(heading_deg: float) -> tuple[int, int]:
    rows = compass(math.radians(heading_deg)).plain.split("\n")
    return next((y, line.index("●")) for y, line in enumerate(rows) if "●" in line)


@pytest.mark.parametrize(
    ("heading", "row_sign", "col_sign"),
    [(0.0, -1, 0), (90.0, 0, 1), (180.0, 1, 0), (270.0, 0, -1), (45.0, -1, 1), (-135.0, 1, -1)],
)
def test_compass_needle_points_along_the_heading(
    heading: float, row_sign: int, col_sign: int
) -> None:
    """The needle's tip lies from the centre in the heading's direction (north up, east right)."""
    rows = compass(None).plain.split("\n")
    cy = next(y for y, line in enumerate(rows) if "+" in line)
    cx = rows[cy].index("+")
    y, x = _tip(heading)
    assert (int(math.copysign(1, y - cy)) if y != cy else 0) == row_sign, (heading, y, cy)
    assert (int(math.copysign(1, x - cx)) if x != cx else 0) == col_sign, (heading, x, cx)


def test_compass_bearing_is_clockwise_from_north() -> None:
    """NED yaw to a compass bearing in [0, 360)."""
    assert compass_bearing(-math.pi / 2) == pytest.approx(270.0)
    assert compass_bearing(math.radians(370.0)) == pytest.approx(10.0)


@pytest.mark.parametrize(("fraction", "left", "right"), [(1.0, 0, 7), (0.0, 0, 0), (-1.0, 7, 0)])
def test_thruster_bars_fill_by_the_fraction(fraction: float, left: int, right: int) -> None:
    """Full forward fills the right half bar, full reverse the left one, zero neither."""
    reverse, forward = thruster_bars(fraction)
    assert BAR_WIDTH // 2 == 7
    assert _screen(reverse, 7, 1)[0].count("█") == left
    assert _screen(forward, 7, 1)[0].count("█") == right


def test_stopped_talking_lines() -> None:
    """Silent past the threshold, present but never heard, or never there (no line)."""
    assert stopped_talking(TalkerView("link", "/link/status", 5.0, True), 3.0, 10.0) == (
        "link stopped talking 5.0 s ago (/link/status)"
    )
    assert stopped_talking(TalkerView("link", "/link/status", 1.0, True), 3.0, 10.0) is None
    silent = stopped_talking(TalkerView("supervisor", "/s", None, True), 3.0, 10.0)
    assert silent == "supervisor is in the graph but silent on /s"
    assert stopped_talking(TalkerView("supervisor", "/s", None, True), 3.0, 1.0) is None
    assert stopped_talking(TalkerView("supervisor", "/s", None, False), 3.0, 10.0) is None


def test_silent_nodes_share_a_line_when_rows_run_out() -> None:
    """At 80x24 three silent nodes and a lost link: the silences merge, nothing is hidden."""
    talkers = (
        TalkerView("link", "/link/status", 4.0, False),
        TalkerView("thruster_interpreter", "/surface/interpreter/status", 3.9, True),
        TalkerView("orientation_controller", "/surface/orientation/status", 3.8, True),
    )
    sup = SupervisorView("manual", "fallback", last_request="mode x: accepted", link_ok=False)
    snap = Snapshot(uptime=9.0, graph_nodes=("a",), sim_time=1.0, supervisor=sup, talkers=talkers)
    lines = _screen(render(snap))
    _assert_fits(lines)
    text = "\n".join(lines)
    line = "stopped talking: link 4s, thruster_interpreter 4s, orientation_controller 4s"
    assert line in text, text
    assert "link not ok" in text, text
    assert "more" not in text, text
    tall = "\n".join(_screen(render(snap, height=30), height=30))
    assert "link stopped talking 4.0 s ago (/link/status; gone from the graph)" in tall, tall


def test_steerable_sonars_fit_with_their_angles() -> None:
    """ALVIN's two steerable sonars: range and beam angle each, whole in the link panel."""
    sonars = (SonarView("sweep", 14.3, True, math.radians(-45.0)),
              SonarView("track", 14.3, True, math.radians(-45.0)))  # fmt: skip
    snap = Snapshot(uptime=1.0, graph_nodes=("a",), sim_time=1.0, sonars=sonars)
    text = "\n".join(_screen(render(snap)))
    assert "sonar sweep 14.3@-45° track 14.3@-45°" in text, text
