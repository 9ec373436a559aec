"""The operator's console display: a snapshot of what the graph last said, rendered with rich.

:class:`Snapshot` holds plain values (None where the graph has said nothing yet); :func:`render`
turns one into a rich :class:`~rich.layout.Layout` that fills the terminal and fits an ssh-sized
80x24 one: a header line (domain, sim time, measured real-time factor), the mode panel, the
attitude against its set points, a compass rose for the heading, the thrusters as bar graphs,
the link, interpreter and sonars, and a line per warning or node that stopped talking. When no
/clock and no node have been heard the whole screen says that the graph is not running.

References:
    Report ch. 8 (the RCV-150 console: depth, altitude, heading, pitch/roll, thruster power as
    bar graphs, a compass rose); docs/console.md.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from rich import box
from rich.bar import Bar
from rich.console import Group, RenderableType
from rich.layout import Layout
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

# Rows of the fixed panels at 80x24: header 1, top 9, middle 8, messages the rest (6).
TOP_ROWS = 9
MIDDLE_ROWS = 8
MODE_COLUMNS = 27
COMPASS_COLUMNS = 23
BAR_WIDTH = 15
# Wall seconds without a message after which a node has stopped talking.
DEFAULT_STALE_AFTER = 3.0
# Wall seconds of discovery before an empty domain is called "not running".
LISTEN_GRACE = 2.0
# Report ch. 6: the slope classes of the terrain ahead (BottomFollowStatus.terrain_type).
TERRAIN_TYPES = {0: "unknown", 1: "1 (45..90°)", 2: "2 (-45..45°)", 3: "3 (-90..-45°)"}
VERTICAL = {-1: "up", 0: "off", 1: "down"}
NONE = "--"


@dataclass(frozen=True)
class SupervisorView:
    """What /surface/supervisor/status said (``last_fallback_time``: s of sim time, NaN never)."""

    mode: str
    owner: str = ""
    available_modes: tuple[str, ...] = ()
    last_fallback_reason: str = ""
    last_fallback_time: float = math.nan
    last_request: str = ""
    sources: tuple[str, ...] = ()
    link_ok: bool = True


@dataclass(frozen=True)
class ControllerView:
    """A controller's status: set point per active axis (rad or m), trouble and reason."""

    name: str
    setpoint: tuple[tuple[str, float], ...] = ()
    saturated: bool = False
    trouble: bool = False
    reason: str = ""


@dataclass(frozen=True)
class ThrusterView:
    """One thruster: signed fraction of its limit (None: limit unknown), N, rad."""

    name: str
    fraction: float | None
    thrust: float
    angle: float = 0.0


@dataclass(frozen=True)
class SonarView:
    """One sonar's last reading: m; ``angle`` rad for a steerable beam (None: fixed)."""

    name: str
    range: float
    valid: bool
    angle: float | None = None


@dataclass(frozen=True)
class LinkView:
    """/link/status: per direction (down, up) counts."""

    mode: str
    delay: float
    range: float
    queued: tuple[int, int] = (0, 0)
    lost: tuple[int, int] = (0, 0)
    dropped: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class InterpreterView:
    """/surface/interpreter/status."""

    state: str
    reason: str = ""
    saturated: bool = False
    scale: float = 1.0
    rejected: int = 0


@dataclass(frozen=True)
class BottomFollowView:
    """/surface/bottom_follow/status (m, m/s)."""

    terrain_type: int
    clearance: float
    distance_setpoint: float
    speed: float
    speed_setpoint: float
    trouble: bool = False
    reason: str = ""


@dataclass(frozen=True)
class AlvinView:
    """/surface/alvin_autopilot/status (rad, m)."""

    slope: float
    track_range: float
    wanted_range: float
    track_valid: bool
    vertical_command: int
    trouble: bool = False
    reason: str = ""


@dataclass(frozen=True)
class TalkerView:
    """A node and the topic it is expected to talk on.

    Args:
        age: wall s since its last message; None: never heard.
        present: the node is in the graph's node list now.
    """

    node: str
    topic: str
    age: float | None
    present: bool


@dataclass(frozen=True)
class Snapshot:
    """What the graph last said, as plain values; None (or empty) where it said nothing.

    Angles rad, lengths m, times s. ``heard_nodes`` are the graph's nodes (the console's own
    excluded); ``uptime`` is how long the console has listened (wall s), so that silence is
    only called silence after ``stale_after``.
    """

    domain: str = "0"
    wall_clock: str = ""
    uptime: float = 0.0
    stale_after: float = DEFAULT_STALE_AFTER
    graph_nodes: tuple[str, ...] = ()
    sim_time: float | None = None
    clock_age: float | None = None
    rtf: float | None = None
    vehicle: str | None = None
    supervisor: SupervisorView | None = None
    attitude: tuple[float, float, float] | None = None
    yaw_rate: float | None = None
    orientation: ControllerView | None = None
    position: ControllerView | None = None
    position_fix: tuple[float, float, float] | None = None
    depth: float | None = None
    altitude: float | None = None
    thrusters: tuple[ThrusterView, ...] = ()
    interpreter: InterpreterView | None = None
    link: LinkView | None = None
    sonars: tuple[SonarView, ...] = ()
    bottom_follow: BottomFollowView | None = None
    alvin: AlvinView | None = None
    talkers: tuple[TalkerView, ...] = field(default_factory=tuple)

    @property
    def heading(self) -> float | None:
        """rad, the yaw angle psi (clockwise from north)."""
        return None if self.attitude is None else self.attitude[2]


def graph_not_running(snap: Snapshot) -> str | None:
    """The plain sentence the console shows when there is no graph, or None when there is.

    For the first LISTEN_GRACE s nothing heard is not yet news: discovery takes a moment.
    """
    if snap.sim_time is None and not snap.graph_nodes:
        if snap.uptime < LISTEN_GRACE:
            return f"Listening for the graph on ROS_DOMAIN_ID={snap.domain} ..."
        return (
            f"The graph is not running: no /clock and no nodes on ROS_DOMAIN_ID={snap.domain} "
            f"(listening for {snap.uptime:.0f} s)."
        )
    return None


def warnings(snap: Snapshot, *, merge_silences: bool = False) -> list[Text]:
    """One line per thing the operator should know, the most urgent first.

    No /clock, then the nodes that stopped talking (one line each, or all on one line with
    ``merge_silences``), then the supervisor's link, the modes' troubles and refusals.
    """
    out: list[Text] = []

    def warn(message: str, style: str = "bold red") -> None:
        out.append(Text(message, style=style, no_wrap=True, overflow="ellipsis"))

    if snap.sim_time is None and snap.uptime >= snap.stale_after:
        seen = ", ".join(snap.graph_nodes)
        warn(f"no /clock: the simulator is not running (nodes seen: {seen})")
    elif snap.clock_age is not None and snap.clock_age > snap.stale_after:
        warn(f"/clock silent for {snap.clock_age:.1f} s: the simulator stopped or ended")
    silent = [
        (t, line)
        for t in snap.talkers
        if (line := stopped_talking(t, snap.stale_after, snap.uptime)) is not None
    ]
    if merge_silences and len(silent) > 1:
        ages = [t.node + ("" if t.age is None else f" {t.age:.0f}s") for t, _ in silent]
        warn("stopped talking: " + ", ".join(ages))
    else:
        for _, line in silent:
            warn(line)
    sup = snap.supervisor
    if sup is not None and not sup.link_ok:
        warn("supervisor: link not ok (the vehicle's messages have gone quiet)")
    for ctl in (snap.orientation, snap.position):
        if ctl is not None and (ctl.trouble or ctl.reason):
            warn(f"{ctl.name}: {'TROUBLE ' if ctl.trouble else ''}{ctl.reason}", "yellow")
    for name, view in (("bottom-follow", snap.bottom_follow), ("alvin", snap.alvin)):
        if view is not None and view.trouble:
            warn(f"{name}: TROUBLE {view.reason}", "yellow")
    if snap.interpreter is not None and snap.interpreter.reason:
        warn(f"interpreter {snap.interpreter.state}: {snap.interpreter.reason}", "yellow")
    return out


def stopped_talking(talker: TalkerView, stale_after: float, uptime: float) -> str | None:
    """The "stopped talking" line of one node, or None while it talks (or was never there)."""
    if talker.age is not None and talker.age > stale_after:
        gone = "" if talker.present else "; gone from the graph"
        return f"{talker.node} stopped talking {talker.age:.1f} s ago ({talker.topic}{gone})"
    if talker.age is None and talker.present and uptime >= stale_after:
        return f"{talker.node} is in the graph but silent on {talker.topic}"
    return None


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    if value is None or not math.isfinite(value):
        return NONE
    return f"{value:{spec}}{unit}"


def _deg(value: float | None, spec: str = "+6.1f") -> str:
    return _fmt(None if value is None else math.degrees(value), spec, "°")


def compass_bearing(heading: float) -> float:
    """Heading in [0, 360) degrees from a yaw angle in rad (NED: clockwise from north)."""
    return math.degrees(heading) % 360.0


def compass(heading: float | None, setpoint: float | None = None) -> Text:
    """A 5-line compass rose with the heading's needle and the set point's mark (rad)."""
    rows, cols, cy, cx = 5, COMPASS_COLUMNS - 2, 2, (COMPASS_COLUMNS - 2) // 2
    grid = [[" "] * cols for _ in range(rows)]
    # The cardinal points on the ring, the intercardinal ones a little inside it.
    ring = [("N", 0.0, 2.0), ("E", 90.0, 2.0), ("S", 180.0, 2.0), ("W", 270.0, 2.0)]
    ring += [("·", a, 1.6) for a in (45.0, 135.0, 225.0, 315.0)]

    def put(bearing: float, radius: float, char: str) -> None:
        # Terminal cells are about twice as tall as wide: the x radius is doubled (and a bit).
        b = math.radians(bearing)
        x = cx + round(radius * 3.2 * math.sin(b))
        y = cy - round(radius * math.cos(b))
        if 0 <= y < rows and 0 <= x < cols:
            grid[y][x] = char

    for char, bearing, radius in ring:
        put(bearing, radius, char)
    if setpoint is not None and math.isfinite(setpoint):
        put(compass_bearing(setpoint), 2.0, "◇")
    if heading is not None and math.isfinite(heading):
        bearing = compass_bearing(heading)
        sector = round(bearing / 45.0) % 4
        needle = "|/─\\"[sector]
        put(bearing, 0.5, needle)
        put(bearing, 1.0, needle)
        put(bearing, 1.5, "●")
    grid[cy][cx] = "+"
    text = Text(no_wrap=True, overflow="crop")
    for i, row in enumerate(grid):
        line = "".join(row)
        text.append(line, style="bold" if i in (0, rows - 1) else "")
        if i < rows - 1:
            text.append("\n")
    return text


def thruster_bars(fraction: float) -> tuple[Bar, Bar]:
    """Reverse and forward half bars either side of the zero mark, full at -1 and +1."""
    f = max(-1.0, min(1.0, fraction))
    color = "red" if abs(fraction) >= 0.999 else "green"
    half = BAR_WIDTH // 2
    reverse = Bar(1.0, 1.0 + min(f, 0.0), 1.0, width=half, color=color)
    forward = Bar(1.0, 0.0, max(f, 0.0), width=half, color=color)
    return reverse, forward


def header(snap: Snapshot) -> Text:
    """The top line: domain, sim time, measured real-time factor, vehicle, wall clock."""
    parts = [
        "uv-sim console",
        f"domain {snap.domain}",
        f"sim {_fmt(snap.sim_time, '.2f', ' s')}",
        f"RTF {_fmt(snap.rtf, '.2f', 'x')}",
    ]
    if snap.vehicle:
        parts.append(snap.vehicle)
    if snap.wall_clock:
        parts.append(snap.wall_clock)
    return Text(" " + " | ".join(parts), style="reverse", no_wrap=True, overflow="ellipsis")


def _kv(rows: Sequence[tuple[str, str, str]], key_width: int = 6) -> Table:
    table = Table.grid(padding=(0, 1), expand=True)
    table.add_column(style="cyan", no_wrap=True, width=key_width)
    table.add_column(no_wrap=True, overflow="ellipsis", ratio=1)
    for key, value, style in rows:
        table.add_row(key, Text(value, style=style, no_wrap=True, overflow="ellipsis"))
    return table


def mode_panel(snap: Snapshot) -> Panel:
    """Mode, owner, forwarded sources, link, last fallback and last request."""
    sup = snap.supervisor
    if sup is None:
        body: RenderableType = Text(
            "no supervisor status:\nnothing heard on\n/surface/supervisor/\nstatus", style="yellow"
        )
    else:
        fallback = NONE
        if sup.last_fallback_reason:
            when = sup.last_fallback_time
            fallback = sup.last_fallback_reason + (f" @{when:.1f}s" if math.isfinite(when) else "")
        body = _kv(
            [
                ("mode", sup.mode or NONE, "bold green" if sup.mode != "manual" else "bold"),
                ("owner", sup.owner or NONE, ""),
                ("from", ", ".join(sup.sources) or NONE, ""),
                ("link", "ok" if sup.link_ok else "LOST", "" if sup.link_ok else "bold red"),
                ("fell", fallback, "yellow" if sup.last_fallback_reason else ""),
                ("modes", " ".join(m.replace("_autopilot", "") for m in sup.available_modes), ""),
                ("", "Ctrl-C quits", "dim"),
            ]
        )
    return Panel(body, title="mode", box=box.ROUNDED, padding=(0, 0))


def _setpoint(ctl: ControllerView | None, axis: str) -> float | None:
    if ctl is None:
        return None
    return dict(ctl.setpoint).get(axis)


def attitude_panel(snap: Snapshot) -> Panel:
    """Roll, pitch, yaw, depth and x/y against their set points; the altitude."""
    table = Table(box=None, padding=(0, 1), show_edge=False, pad_edge=False, expand=True)
    table.add_column("", style="cyan", no_wrap=True)
    table.add_column("now", justify="right", no_wrap=True)
    table.add_column("set", justify="right", no_wrap=True)
    att = snap.attitude or (None, None, None)
    ori, pos = snap.orientation, snap.position
    for i, axis in enumerate(("roll", "pitch", "yaw")):
        table.add_row(axis, _deg(att[i]), _deg(_setpoint(ori, axis)))
    depth_set = _setpoint(pos, "z")
    table.add_row("depth", _fmt(snap.depth, ".2f", " m"), _fmt(depth_set, ".2f", " m"))
    # The body origin's height; the bottom follower's set distance is hull to bottom, so it is
    # shown against its own clearance on the status line, not here.
    table.add_row("alt", _fmt(snap.altitude, ".2f", " m"), NONE)
    fix = snap.position_fix
    now_xy = NONE if fix is None else f"{fix[0]:+.1f},{fix[1]:+.1f}"
    x_set, y_set = _setpoint(pos, "x"), _setpoint(pos, "y")
    set_xy = NONE if x_set is None or y_set is None else f"{x_set:+.1f},{y_set:+.1f}"
    table.add_row("x,y", now_xy, set_xy)
    return Panel(table, title="attitude / position", box=box.ROUNDED, padding=(0, 0))


def compass_panel(snap: Snapshot) -> Panel:
    """The compass rose, the heading in degrees and the yaw rate."""
    heading = snap.heading
    set_yaw = _setpoint(snap.orientation, "yaw")
    hdg = NONE if heading is None else f"{compass_bearing(heading):05.1f}°"
    rate = _deg(snap.yaw_rate, "+.1f")
    line = Text(f"hdg {hdg} r {rate}/s", no_wrap=True, overflow="ellipsis")
    if set_yaw is not None:
        line.append(f"\nset {compass_bearing(set_yaw):05.1f}° ◇", style="dim")
    return Panel(
        Group(compass(heading, set_yaw), line), title="heading", box=box.ROUNDED, padding=(0, 0)
    )


def thrusters_panel(snap: Snapshot) -> Panel:
    """A signed bar per thruster: fraction of its full thrust, reverse to the left."""
    if not snap.thrusters:
        body: RenderableType = Text("no /vehicle/thruster_command yet", style="yellow")
    else:
        table = Table.grid(padding=0)
        table.add_column(no_wrap=True, overflow="ellipsis", width=14)
        table.add_column(no_wrap=True, width=BAR_WIDTH // 2)
        table.add_column(no_wrap=True, width=1)
        table.add_column(no_wrap=True, width=BAR_WIDTH // 2)
        table.add_column(justify="right", no_wrap=True)
        for t in snap.thrusters:
            angle = "" if abs(t.angle) < 1e-9 else f" {math.degrees(t.angle):+.0f}°"
            if t.fraction is None:
                table.add_row(
                    t.name, Text("(limit unknown)", style="dim"), "", "", f"{t.thrust:.0f} N"
                )
            else:
                reverse, forward = thruster_bars(t.fraction)
                percent = 100.0 * t.fraction
                pct = f"{0.0 if abs(percent) < 0.5 else percent:+5.0f}%{angle}"
                table.add_row(t.name, reverse, "│", forward, pct)
        body = table
    return Panel(body, title="thrusters (% of max)", box=box.ROUNDED, padding=(0, 0))


def _pair(values: tuple[int, int]) -> str:
    return f"↓{values[0]} ↑{values[1]}"


def sonar_text(sonars: Sequence[SonarView]) -> Text:
    """``A 12.30 B -- ...``: range or -- (no echo) per sonar; a steerable one with its angle."""
    text = Text(no_wrap=True, overflow="fold")
    for i, s in enumerate(sonars):
        if i:
            text.append(" ")
        text.append(s.name + " ", style="cyan")
        if s.valid and math.isfinite(s.range):
            # cm below 10 m (a bottom follower's clearance), dm above (ALVIN's 0.1 m sonars)
            text.append(f"{s.range:.2f}" if s.range < 10.0 else f"{s.range:.1f}")
        else:
            text.append(NONE, style="red")
        if s.angle is not None:
            text.append(f"@{math.degrees(s.angle):+.0f}°", style="dim")
    return text


def link_panel(snap: Snapshot) -> Panel:
    """Link delay, queues and losses; the interpreter's state; the sonars' validity."""
    rows: list[tuple[str, str, str]] = []
    link = snap.link
    if link is None:
        rows.append(("link", "no /link/status", "yellow"))
    else:
        rows.append(("link", f"{link.mode} {link.delay:.3f} s {link.range:.0f} m", ""))
        rows.append(("queue", _pair(link.queued), ""))
        lost = sum(link.lost) + sum(link.dropped)
        rows.append(
            ("lost", f"{_pair(link.lost)} drop {_pair(link.dropped)}", "yellow" if lost else "")
        )
    interp = snap.interpreter
    if interp is None:
        rows.append(("interp", "no status", "yellow"))
    else:
        extra = f" sat x{interp.scale:.2f}" if interp.saturated else ""
        extra += f" rej {interp.rejected}" if interp.rejected else ""
        style = "" if interp.state == "ACTIVE" else "bold red"
        rows.append(("interp", interp.state + extra, style))
    sonar = Text("sonar ", style="cyan", no_wrap=True, overflow="fold")
    sonar.append_text(sonar_text(snap.sonars) if snap.sonars else Text(NONE, style="dim"))
    return Panel(Group(_kv(rows), sonar), title="link / sensors", box=box.ROUNDED, padding=(0, 0))


def autopilot_line(snap: Snapshot) -> Text:
    """Bottom-follow's terrain type and servo, or ALVIN's slope estimate and track sonar."""
    bf, alvin = snap.bottom_follow, snap.alvin
    if bf is not None:
        kind = TERRAIN_TYPES.get(bf.terrain_type, str(bf.terrain_type))
        return Text(
            f"bottom-follow: type {kind} clearance {_fmt(bf.clearance, '.2f')}/"
            f"{_fmt(bf.distance_setpoint, '.2f')} m speed {_fmt(bf.speed, '.2f')}/"
            f"{_fmt(bf.speed_setpoint, '.2f')} m/s",
            no_wrap=True,
            overflow="ellipsis",
        )
    if alvin is not None:
        track = _fmt(alvin.track_range, ".1f") if alvin.track_valid else NONE
        return Text(
            f"ALVIN: slope estimate {_deg(alvin.slope, '+.1f')}  track {track}/"
            f"{_fmt(alvin.wanted_range, '.1f')} m  vertical "
            f"{VERTICAL.get(alvin.vertical_command, str(alvin.vertical_command))}",
            no_wrap=True,
            overflow="ellipsis",
        )
    return Text("bottom-follow / ALVIN autopilot: no status", style="dim", no_wrap=True)


def messages_panel(snap: Snapshot, rows: int) -> Panel:
    """The autopilot line, the last request, then warnings and silent nodes (as fit in ``rows``)."""
    lines = [autopilot_line(snap)]
    sup = snap.supervisor
    if sup is not None and sup.last_request:
        lines.append(Text(f"last request: {sup.last_request}", no_wrap=True, overflow="ellipsis"))
    warns = warnings(snap)
    if not warns:
        talking = [t.node for t in snap.talkers if t.age is not None]
        ok = "talking: " + (", ".join(talking) if talking else "nobody yet")
        warns = [Text(ok, style="green", no_wrap=True, overflow="ellipsis")]
    room = max(1, rows - len(lines))
    if len(warns) > room:
        warns = warnings(snap, merge_silences=True)
    if len(warns) > room:
        hidden = len(warns) - room + 1
        warns = [*warns[: room - 1], Text(f"... and {hidden} more", style="bold red")]
    return Panel(Group(*lines, *warns), title="status", box=box.ROUNDED, padding=(0, 0))


def not_running_panel(message: str, snap: Snapshot) -> Panel:
    """The whole body when there is no graph: the sentence and what the console listens for."""
    if snap.uptime < LISTEN_GRACE:
        return Panel(Text(message), title="listening", box=box.HEAVY, padding=(1, 2))
    text = Text(message, style="bold red")
    text.append(
        "\n\nStart one with scripts/run.sh (same ROS_DOMAIN_ID), or check ROS_DOMAIN_ID and "
        "ROS_AUTOMATIC_DISCOVERY_RANGE. This display updates by itself when the graph appears.",
        style="",
    )
    return Panel(text, title="no graph", box=box.HEAVY, padding=(1, 2))


def render(snap: Snapshot, height: int = 24) -> Layout:
    """The whole display for a terminal ``height`` rows tall (at least 24 keeps every panel)."""
    layout = Layout()
    message = graph_not_running(snap)
    if message is not None:
        layout.split_column(Layout(header(snap), size=1), Layout(not_running_panel(message, snap)))
        return layout
    bottom_rows = max(3, height - 1 - TOP_ROWS - MIDDLE_ROWS)
    top, middle = Layout(size=TOP_ROWS), Layout(size=MIDDLE_ROWS)
    top.split_row(
        Layout(mode_panel(snap), size=MODE_COLUMNS),
        Layout(attitude_panel(snap)),
        Layout(compass_panel(snap), size=COMPASS_COLUMNS),
    )
    middle.split_row(Layout(thrusters_panel(snap)), Layout(link_panel(snap)))
    layout.split_column(
        Layout(header(snap), size=1),
        top,
        middle,
        Layout(messages_panel(snap, bottom_rows - 2)),
    )
    return layout
