"""The supervisor's mode machine: which source commands the thrusters, and when to fall back.

The report's supervisory idea (ch. 1): the operator plans, teaches, monitors and intervenes;
an automatic mode hands control back to manual when it gets into trouble. This module is the
whole of that logic as plain Python; the ``supervisor`` node only translates messages.

**Modes** (:class:`Mode`): ``manual`` (teleop), ``orientation``, ``position``,
``bottom_follow``, ``alvin_autopilot``. Which ones a vehicle allows follows from its thrusters
(:func:`mode_availability`); the report's rule that position and orientation control do not run
together (ch. 5.1) holds for vehicles where one thruster serves both a force and a moment
(:func:`~uv_sim_node.core.allocation.exclusive_with_orientation`: the RCV-150, ALVIN): there
``position`` keeps only the orientation controller's yaw hold.

**Forwarding** (:func:`routes`): per mode, which wrench components of which source reach the
vehicle. Every source publishes its own demand; the supervisor combines the newest demand of
each routed source, component by component, and forwards the result as soon as one arrives.

**Fallback to manual** (:meth:`Supervisor.tick` and the ``on_*`` inputs), each with a reason
whose first word is its kind: ``operator`` (sticks moved in an automatic mode), ``trouble``
(the active mode's status says so), ``link lost`` (no IMU or interpreter status for
``link_timeout``), ``sensor invalid`` (a sensor the mode needs non-finite or missing for
``sensor_timeout``), ``clearance`` (below ``clearance_margin``), ``silent`` (the active
controller sent nothing for ``source_timeout``). After any fallback but ``operator``, manual
holds the vehicle (:meth:`Supervisor.hold_wrench`: thrust that cancels the net buoyancy, no
more) until the operator acts: a neutral teleop demand followed by a new one, or a mode
request. (With ``operator`` the operator is already acting: the sticks go through.)

References:
    Kazerooni and Sheridan, MITSG 82-19 (1982), ch. 1 (supervisory control), ch. 5.1 (position
    and orientation control not simultaneous), ch. 6-7 (bottom following, ALVIN's autopilot).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uv_control_nodes.core.modes import AUTOMATIC, TELEOP, Mode, parse_mode
from uv_sim_node.core.allocation import Allocator, exclusive_with_orientation
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.kinematics import rotation_matrix
from uv_sim_node.core.scenario import DEFAULT_CONTROL_MODE
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams

__all__ = [
    "AXIS_WORDS",
    "Answer",
    "Capabilities",
    "Route",
    "Supervisor",
    "SupervisorConfig",
    "SupervisorState",
    "control_section",
    "mode_availability",
    "routes",
]


AXIS_WORDS = ("surge", "sway", "heave", "roll", "pitch", "yaw")
"""Names of the wrench components X, Y, Z, K, M, N."""
SETPOINT_SIZES: dict[Mode, tuple[int, ...]] = {
    Mode.ORIENTATION: (3,),
    Mode.POSITION: (3,),
    Mode.BOTTOM_FOLLOW: (2, 4),
    Mode.ALVIN_AUTOPILOT: (2,),
}
"""How many values a set point of each mode has (uv_msgs/srv/SetSetpoint)."""
INTERVENTION = "operator"
"""The requester whose request for manual is an intervention (the sticks moved)."""


@dataclass(frozen=True)
class SupervisorConfig:
    """Timeouts and margins of the fallback rules (s of sim time, m).

    Args:
        link_timeout: s without ``/surface/imu`` or ``/surface/interpreter/status`` (5 Hz)
            after which the link is lost.
        sensor_timeout: s a sensor the mode needs may stay invalid (non-finite) or silent.
        source_timeout: s the active automatic source may send nothing; also the age after
            which a routed source's last demand no longer counts (its components go to zero).
        teleop_timeout: s after which the teleop demand is stale: manual then sends zero.
        clearance_margin: m, the smallest clearance an automatic mode over the bottom may keep.
        status_period: s, the status is republished at least this often.
        stall_tolerance: s of wall time. A stream (the link's messages, a sensor, the active
            controller) counts as quiet only once the wall clock too has moved this long since
            it was last heard: above real time a process starved for a moment on a loaded
            machine (0.3 s of wall time is 1.5 s of sim time at 5x) is not a lost link. It
            applies only when the shell reports wall time (``set_wall``); 0 disables it.
        allowed_requesters: the only ``requester`` names the services take (empty: any). The
            DDS in these wheels has no security plugins, so anyone on the domain may call;
            a list keeps a stray script or node from switching modes by mistake. It is not
            authentication (a name can be claimed): README "Who may command the vehicle".
    """

    link_timeout: float = 1.5
    sensor_timeout: float = 3.0
    source_timeout: float = 1.0
    teleop_timeout: float = 0.5
    clearance_margin: float = 1.0
    status_period: float = 0.5
    stall_tolerance: float = 1.0
    allowed_requesters: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in (
            "link_timeout",
            "sensor_timeout",
            "source_timeout",
            "teleop_timeout",
            "clearance_margin",
            "status_period",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ConfigError(name, "must be a number > 0 (s or m)", value)
        value = self.stall_tolerance
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise ConfigError("stall_tolerance", "must be a number >= 0 (s)", value)
        for name in self.allowed_requesters:
            if not (isinstance(name, str) and name.strip() == name and name):
                raise ConfigError(
                    "allowed_requesters", "must be non-empty names without spaces", name
                )


@dataclass(frozen=True)
class Capabilities:
    """What the vehicle's thrusters and sensors allow.

    Args:
        vehicle: its name.
        actuated_axes: wrench components the thrusters can produce (0..5: X, Y, Z, K, M, N).
        exclusive: position and orientation control must not run together (ch. 5.1).
        sonars: names of its sonars.
        net_buoyancy: N, B - W (> 0: it floats up); the hold after a fallback cancels it.
    """

    vehicle: str
    actuated_axes: tuple[int, ...]
    exclusive: bool
    sonars: tuple[str, ...] = ()
    net_buoyancy: float = 0.0

    @classmethod
    def from_vehicle(cls, params: VehicleParams) -> Capabilities:
        """Read them from the vehicle's parameters (its allocator and sonars)."""
        axes = tuple(int(a) for a in Allocator(params).actuated_axes)
        return cls(
            vehicle=params.name,
            actuated_axes=axes,
            exclusive=exclusive_with_orientation(params),
            sonars=tuple(s.name for s in params.sonars),
            net_buoyancy=float(params.buoyancy - params.weight),
        )


def mode_availability(caps: Capabilities) -> dict[Mode, str]:
    """Per mode, "" when the vehicle allows it, else why not."""
    axes = set(caps.actuated_axes)
    out: dict[Mode, str] = {Mode.MANUAL: ""}
    out[Mode.ORIENTATION] = "" if axes & {3, 4, 5} else f"{caps.vehicle} actuates no rotation"
    out[Mode.POSITION] = "" if axes & {0, 1, 2} else f"{caps.vehicle} actuates no translation"
    if not caps.sonars:
        out[Mode.BOTTOM_FOLLOW] = f"{caps.vehicle} has no sonar to follow the bottom with"
    elif not {0, 2} <= axes:
        out[Mode.BOTTOM_FOLLOW] = f"{caps.vehicle} cannot both surge and heave"
    else:
        out[Mode.BOTTOM_FOLLOW] = ""
    # The autopilot is ALVIN's own (ch. 7): stern prop, vertical props and two steered sonars.
    out[Mode.ALVIN_AUTOPILOT] = (
        ""
        if caps.vehicle.lower() == "alvin"
        else f"the ALVIN autopilot is ALVIN's (not {caps.vehicle})"
    )
    return out


@dataclass(frozen=True)
class Route:
    """Components ``axes`` (0..5) of ``source``'s demand are forwarded; ``label`` names it.

    A route that is not ``required`` is in force only while its source is in the graph (the
    yaw hold under ``position``): the mode runs without it, and it does not fall silent.
    """

    source: str
    axes: tuple[int, ...]
    label: str
    required: bool = True


def routes(mode: Mode, caps: Capabilities) -> tuple[Route, ...]:
    """The forwarding table: which wrench components of which source reach the vehicle.

    ``bottom_follow`` forwards the bottom follower's X, Y, Z and N: its core holds the yaw
    itself. In ``position`` the orientation controller keeps the yaw (N) on a vehicle that
    cannot do both (the RCV-150: "orientation:yaw"), and all its moments on one that can;
    both only while an orientation controller is in the graph (not ``required``).
    """
    if mode is Mode.MANUAL:
        return (Route(TELEOP, (0, 1, 2, 3, 4, 5), TELEOP),)
    if mode is Mode.ORIENTATION:
        return (Route("orientation", (3, 4, 5), "orientation"),)
    if mode is Mode.POSITION:
        out = [Route("position", (0, 1, 2), "position")]
        if not caps.exclusive:
            out.append(Route("orientation", (3, 4, 5), "orientation", required=False))
        elif 5 in caps.actuated_axes:
            out.append(Route("orientation", (5,), "orientation:yaw", required=False))
        return tuple(out)
    if mode is Mode.BOTTOM_FOLLOW:
        return (Route("bottom_follow", (0, 1, 2, 5), "bottom_follow"),)
    return (Route("alvin_autopilot", (0, 1, 2, 3, 4, 5), "alvin_autopilot"),)


# Sensors each mode needs beyond the IMU (whose loss is the link's): name -> modes.
_NEEDS: dict[Mode, tuple[str, ...]] = {
    Mode.MANUAL: (),
    Mode.ORIENTATION: ("imu",),
    Mode.POSITION: ("imu", "depth", "position_fix"),
    Mode.BOTTOM_FOLLOW: ("imu", "depth"),
    Mode.ALVIN_AUTOPILOT: ("imu", "depth"),
}


@dataclass(frozen=True)
class Answer:
    """The answer to a request: accepted or not, why, and the mode in force after it."""

    accepted: bool
    reason: str
    mode: Mode


@dataclass(frozen=True)
class SupervisorState:
    """What the status topic carries (uv_msgs/SupervisorStatus)."""

    mode: Mode
    owner: str
    available_modes: tuple[str, ...]
    last_fallback_reason: str
    last_fallback_time: float
    last_request: str
    sources: tuple[str, ...]
    link_ok: bool
    holding_zero: bool  # holding after a fallback (the trim of hold_wrench, not the sticks)


@dataclass
class _Sensor:
    last_heard: float | None = None
    invalid_since: float | None = None


@dataclass
class _Demand:
    t: float
    wrench: FloatArray


@dataclass
class _Health:
    """The newest status of one source."""

    trouble: bool = False
    reason: str = ""
    clearance: float = math.nan


@dataclass
class Supervisor:
    """The mode machine. Feed it sim time and messages; it says what to forward.

    Args:
        caps: what the vehicle allows.
        config: timeouts and margins.
        mode: the initial mode (the scenario's ``control.mode``, or manual).
        owner: who chose it (``scenario``).
        t0: s, sim time at start (the link's timeout counts from it).
        deferred: the time-outs are judged only by :meth:`settle`, not on every input (sync
            pacing: once per round, at its time, with every input of the round in).
    """

    caps: Capabilities
    config: SupervisorConfig = field(default_factory=SupervisorConfig)
    mode: Mode = Mode.MANUAL
    owner: str = "scenario"
    t0: float = 0.0
    deferred: bool = False

    def __post_init__(self) -> None:
        self._available = mode_availability(self.caps)
        why = self._available[self.mode]
        if why:
            raise ConfigError("mode", f"not available: {why}", self.mode.value)
        self._t = self.t0
        self._mode_since = self.t0
        self._mode_fresh = False  # no advance of the clock yet since the mode changed
        # Wall time (s, any epoch) now and when each stream was last heard: see stall_tolerance.
        self._wall = math.nan
        self._walls: dict[str, float] = {}
        self._present: frozenset[str] | None = None
        self._routes = self._in_force(self.mode)
        self._link: dict[str, float] = {"imu": self.t0, "interpreter": self.t0}
        self._sensors: dict[str, _Sensor] = {}
        self._demands: dict[str, _Demand] = {}
        self._health: dict[str, _Health] = {}
        self._fallback_reason = ""
        self._fallback_time = math.nan
        self._last_request = ""
        self._holding_zero = False
        self._euler = np.zeros(3)  # rad, the newest attitude (the hold's trim follows it)
        self._teleop_neutral = False
        self._published_link_ok = True
        self._version = 0

    # -- what is in force -------------------------------------------------------------------

    @property
    def t(self) -> float:
        """s, the newest sim time seen."""
        return self._t

    @property
    def version(self) -> int:
        """Increases on every change of the published state (the node republishes then)."""
        return self._version

    def routes(self) -> tuple[Route, ...]:
        """The forwarding table in force."""
        return self._routes

    def link_ok(self) -> bool:
        """False while the IMU or the interpreter's status has been quiet for the timeout."""
        return not self._link_quiet()

    def state(self) -> SupervisorState:
        """What the status topic carries."""
        return SupervisorState(
            mode=self.mode,
            owner=self.owner,
            available_modes=tuple(m.value for m, why in self._available.items() if not why),
            last_fallback_reason=self._fallback_reason,
            last_fallback_time=self._fallback_time,
            last_request=self._last_request,
            sources=tuple(r.label for r in self._routes),
            link_ok=self.link_ok(),
            holding_zero=self._holding_zero,
        )

    # -- requests ---------------------------------------------------------------------------

    def request_mode(
        self, name: str, requester: str, present: Iterable[str] | None = None
    ) -> Answer:
        """An operator's request for a mode: accepted, or refused with the reason.

        Args:
            name: the mode wanted.
            requester: who asks (``console``, ``teleop``...); ``operator`` asking for manual
                from an automatic mode is an intervention (fallback reason ``operator``).
            present: sources that have a publisher in the graph (None: do not check).
        """
        mode = parse_mode(name)
        who = requester or "?"
        refused = self.check_requester(requester)
        if refused:
            return self._answer(False, refused, name, who)
        if mode is None:
            choices = ", ".join(m.value for m in Mode)
            return self._answer(False, f"unknown mode {name!r} (one of {choices})", name, who)
        if mode is Mode.MANUAL and requester == INTERVENTION and self.mode is not Mode.MANUAL:
            self._fall_back(INTERVENTION, hold=False)
            return self._answer(True, "manual: the operator took over", name, who)
        why = self._available[mode]
        if why:
            return self._answer(False, f"{mode.value} is not available: {why}", name, who)
        if mode is not Mode.MANUAL:
            if not self.link_ok():
                return self._answer(
                    False, f"{mode.value} refused: {self._link_reason()}", name, who
                )
            if present is not None:
                self._present = frozenset(present)
                missing = [
                    r.source
                    for r in routes(mode, self.caps)
                    if r.required and r.source not in self._present
                ]
                if missing:
                    topics = ", ".join(f"/surface/{s}/body_command" for s in missing)
                    return self._answer(
                        False, f"{mode.value} refused: no controller publishes {topics}", name, who
                    )
            bad = self._sensor_trouble(mode, now_only=True)
            if bad:
                return self._answer(False, f"{mode.value} refused: {bad}", name, who)
        self._holding_zero = False
        if mode is self.mode:
            self.owner = who
            self._touch()
            return self._answer(True, f"already in {mode.value}", name, who)
        self._set_mode(mode, who)
        what = {
            Mode.MANUAL: "manual: the sticks command the thrusters",
            Mode.ORIENTATION: "orientation: holding the current attitude",
            Mode.POSITION: "position: holding the current position"
            + (
                " (yaw hold only: not with orientation control, ch. 5.1)"
                if self.caps.exclusive
                else ""
            ),
            Mode.BOTTOM_FOLLOW: "bottom_follow: holding the current clearance",
            Mode.ALVIN_AUTOPILOT: "alvin_autopilot: engaged",
        }[mode]
        return self._answer(True, what, name, who)

    def check_requester(self, requester: str) -> str:
        """Why ``requester`` may not use the services ("": it may; any, with no list)."""
        allowed = self.config.allowed_requesters
        if not allowed or requester in allowed:
            return ""
        names = ", ".join(allowed)
        return f"requester {requester or '?'!r} is not allowed (allowed_requesters: {names})"

    def check_setpoint(self, name: str, values: Sequence[float]) -> str:
        """Why a set point for mode ``name`` may not go to its controller ("": it may).

        A set point goes only to a controller whose demands are forwarded now: the mode in
        force, or the orientation controller's yaw hold under ``position``. On a vehicle that
        cannot do both (ch. 5.1) the yaw hold takes a heading only: roll or pitch is refused.
        The controller checks the values' ranges itself.
        """
        mode = parse_mode(name)
        if mode is None or mode is Mode.MANUAL:
            return (
                f"no set point for mode {name!r} (one of {', '.join(m.value for m in AUTOMATIC)})"
            )
        sizes = SETPOINT_SIZES[mode]
        if len(values) not in sizes:
            want = " or ".join(str(n) for n in sizes)
            return f"{mode.value} set point must have {want} values (got {len(values)})"
        for i, v in enumerate(values):
            if not math.isfinite(float(v)):
                return f"{mode.value} set point value [{i}] = {v!r} refused: must be finite"
        routed = [r for r in self._routes if r.source == mode.value]
        if not routed:
            return f"{mode.value} is not in force (mode {self.mode.value}): ask for the mode first"
        if routed[0].axes == (5,):
            for i, axis in ((0, "roll"), (1, "pitch")):
                if float(values[i]) != 0.0:
                    return (
                        f"{axis} {float(values[i])!r} rad refused: {self.mode.value} mode on "
                        f"{self.caps.vehicle} keeps only the yaw hold (position and orientation "
                        "control not together, ch. 5.1); send [0, 0, yaw]"
                    )
        return ""

    def set_present(self, sources: Iterable[str]) -> None:
        """The sources that have a publisher in the graph now (optional routes follow them)."""
        present = frozenset(sources)
        if present != self._present:
            self._present = present
            routes_now = self._in_force(self.mode)
            if routes_now != self._routes:
                self._routes = routes_now
                self._touch()

    def _in_force(self, mode: Mode) -> tuple[Route, ...]:
        return tuple(
            r
            for r in routes(mode, self.caps)
            if r.required or self._present is None or r.source in self._present
        )

    def note_request(self, text: str) -> None:
        """Record a request and its answer for the status (``last_request``)."""
        self._last_request = text
        self._touch()

    # -- inputs -----------------------------------------------------------------------------

    def set_wall(self, wall: float) -> None:
        """The wall clock now (s of a monotonic clock, any epoch), for ``stall_tolerance``.

        A shell calls it before handing over each message; without it the time-outs are in sim
        time alone.
        """
        if math.isfinite(wall):
            self._wall = max(wall, self._wall) if math.isfinite(self._wall) else wall
            self._walls.setdefault("mode", self._wall)  # the initial mode starts now

    def tick(self, t: float) -> None:
        """Advance to sim time ``t`` (s) and apply the time-outs (unless ``deferred``)."""
        self._t = max(self._t, t)
        if not self.deferred:
            self.settle(t)

    def settle(self, t: float) -> None:
        """Advance to sim time ``t`` (s) and apply the time-outs now, deferred or not."""
        self._t = max(self._t, t)
        self._check()
        if self.link_ok() != self._published_link_ok:
            self._touch()

    def next_deadline(self) -> float | None:
        """s of sim time at which a time-out would trip if nothing more came (None: none runs).

        It trips at the first check strictly after it. A caller that checks only now and then (sync
        pacing) checks again just after it, so a fallback happens at the same sim time however the
        checks fall.
        """
        if self.mode is Mode.MANUAL:
            return None  # manual never falls back
        c = self.config
        out = [t + c.link_timeout for t in self._link.values()]
        for r in self._routes:
            if r.required:
                d = self._demands.get(r.source)
                since = max(d.t if d else self._mode_since, self._mode_since)
                out.append(since + c.source_timeout)
        for name in _NEEDS[self.mode]:
            sensor = self._sensors.get(name)
            if sensor is None:
                out.append(self._mode_since + c.sensor_timeout)
            elif sensor.invalid_since is not None:
                out.append(sensor.invalid_since + c.sensor_timeout)
            elif sensor.last_heard is not None:
                out.append(max(sensor.last_heard, self._mode_since) + c.sensor_timeout)
        later = [t for t in out if t >= self._t]
        return min(later) if later else None

    def on_link(self, kind: str, t: float) -> None:
        """A message came up the link: ``imu`` or ``interpreter`` (status)."""
        self._link[kind] = max(self._link.get(kind, t), t)
        self._heard(f"link:{kind}")
        self.tick(t)

    def on_sensor(self, name: str, t: float, valid: bool) -> None:
        """A sensor sample (``imu``, ``depth``, ``position_fix``): valid = finite values."""
        s = self._sensors.setdefault(name, _Sensor())
        if s.last_heard is not None and t < s.last_heard:
            # An old sample (a late one, a replay): it says nothing of now, and taking its time
            # as the newest would make the sensor look silent (found by the fault campaign: a
            # 10 s old depth message made position fall back at once).
            return
        s.last_heard = t
        self._heard(f"sensor:{name}")
        if valid:
            s.invalid_since = None
        elif s.invalid_since is None:
            s.invalid_since = t
        self.tick(t)

    def on_attitude(self, euler: Sequence[float] | FloatArray) -> None:
        """The newest attitude [phi, theta, psi] (rad); a non-finite one is ignored."""
        e = np.asarray(euler, dtype=float).reshape(3)
        if np.all(np.isfinite(e)):
            self._euler = e

    def hold_wrench(self) -> FloatArray:
        """The body wrench [X, Y, Z, K, M, N] (N, N m) that holds the vehicle after a fallback.

        It is the trim that cancels the net buoyancy (NED force [0, 0, B - W], as the position
        controller feeds it forward, ch. 5), rotated into body axes at the newest attitude; the
        components the thrusters cannot make are zero. In still water the vehicle then neither
        rises nor sinks (a buoyant RCV-150 given zero thrust rises at ~0.16 m/s); a current still
        carries it.
        """
        force = rotation_matrix(self._euler).T @ np.array([0.0, 0.0, self.caps.net_buoyancy])
        out = np.zeros(6)
        for a in self.caps.actuated_axes:
            if a < 3:
                out[a] = float(force[a])
        return out

    def on_status(
        self, source: str, t: float, trouble: bool, reason: str, clearance: float = math.nan
    ) -> None:
        """A source's status: its trouble flag, reason and (over the bottom) clearance, m."""
        self._health[source] = _Health(trouble, reason, clearance)
        self.tick(t)

    def on_demand(
        self, source: str, t: float, wrench: Sequence[float] | FloatArray
    ) -> FloatArray | None:
        """A source's demand arrived: the wrench to forward now, or None (not routed).

        The forwarded wrench takes each routed component from its source's newest demand
        (zero when that is older than ``source_timeout``); the others are zero.
        """
        w = np.asarray(wrench, dtype=float).reshape(6)
        if not np.all(np.isfinite(w)):
            return None  # never NaN to a thruster: a bad demand is dropped
        if self.late_demand(source, t):
            return None
        self._demands[source] = _Demand(t, w)
        self._heard(f"demand:{source}")
        self.tick(t)
        if source == TELEOP and self.mode is Mode.MANUAL and self._holding_zero:
            # After a fallback: zero until the sticks have been neutral once, then moved.
            if not np.any(w):
                self._teleop_neutral = True
            elif self._teleop_neutral:
                self._holding_zero = False
                self._touch()
        if not any(r.source == source for r in self._routes):
            return None
        return self._combine(t)

    def late_demand(self, source: str, t: float) -> str:
        """Why a demand of ``source`` stamped ``t`` is not its newest ("" when it is).

        A late (or replayed) demand must not take the newest one's place: its stamp would
        make the source look silent since then (a 60 s old one made orientation fall back
        'silent ... for 36 s': fault campaign).
        """
        d = self._demands.get(source)
        if d is not None and t < d.t:
            return f"stamp {t:.3f} s is older than {source}'s newest demand ({d.t:.3f} s)"
        return ""

    def keepalive(self, t: float) -> FloatArray | None:
        """In manual with no fresh teleop demand: the zero wrench that keeps the watchdog fed.

        Called at the IMU's rate; None when the teleop's own stream is doing it.
        """
        self.tick(t)
        if self.mode is not Mode.MANUAL:
            return None
        d = self._demands.get(TELEOP)
        if d is not None and t - d.t <= self.config.teleop_timeout:  # see _combine: not _t
            return None
        return self.hold_wrench() if self._holding_zero else np.zeros(6)

    # -- internals --------------------------------------------------------------------------

    def _combine(self, now: float) -> FloatArray:
        """The forwarded wrench for a demand stamped ``now``.

        A source's age is counted from ``now``, not from the newest ``/clock``: above real
        time the sensor pipeline (link, controller) may trail the clock by more than the
        timeout on a loaded machine, and a demand that has just come must not be zeroed as
        stale (measured: a 300 s position_step at 5x forwarded zeros most of the run).
        """
        out = np.zeros(6)
        if self.mode is Mode.MANUAL and self._holding_zero:
            return self.hold_wrench()
        for r in self._routes:
            d = self._demands.get(r.source)
            limit = self.config.teleop_timeout if r.source == TELEOP else self.config.source_timeout
            if d is None or now - d.t > limit:
                continue
            for a in r.axes:
                out[a] = d.wrench[a]
        return out

    def _check(self) -> None:
        if self._mode_fresh and self._t > self._mode_since:  # the first advance since
            self._mode_fresh = False
            if self._t - self._mode_since > 0.5 * self.config.source_timeout:
                # The mode was accepted while this clock lagged the world's (in sync a
                # request is served between rounds, the sensors held to a round's end): its
                # grace starts now, or its source looks silent since then (the soak: position
                # fell back 0.01 s after it was accepted, "no command for 1.01 s").
                self._mode_since = self._t
        if self.mode is Mode.MANUAL:
            return
        reason = ""
        if self._link_quiet():
            reason = self._link_reason()
        if not reason:
            reason = self._sensor_trouble(self.mode, now_only=False)
        if not reason:
            for r in self._routes:
                h = self._health.get(r.source)
                if h is not None and h.trouble:
                    reason = f"trouble: {r.source}: {h.reason or 'no reason given'}"
                    break
                if h is not None and h.clearance < self.config.clearance_margin:
                    reason = (
                        f"clearance: {h.clearance:.2f} m below the margin "
                        f"{self.config.clearance_margin:g} m ({r.source})"
                    )
                    break
        # A controller is paced by the IMU: without it, its silence is the link's (the IMU
        # has stopped for about as long; half the timeout tells the two apart).
        # Raw sim age, no stall_tolerance: the tolerance would keep a stopped IMU "fresh" for
        # its wall second while the controller's (earlier) last demand already counts as
        # silent: a lost link read as "silent" (seen at 2x in a fresh-clone CI run).
        imu_fresh = self._t - self._link["imu"] <= 0.5 * self.config.source_timeout
        if not reason and imu_fresh:
            for r in self._routes:
                if not r.required:
                    continue
                d = self._demands.get(r.source)
                since = self._mode_since if d is None else max(d.t, self._mode_since)
                if self._quiet(since, f"demand:{r.source}", "mode") > self.config.source_timeout:
                    reason = (
                        f"silent: {r.source} sent no command for {self._t - since:.2f} s "
                        f"(source_timeout {self.config.source_timeout:g} s)"
                    )
                    break
        if reason:
            self._fall_back(reason, hold=True)

    def _heard(self, key: str) -> None:
        if math.isfinite(self._wall):
            self._walls[key] = self._wall

    def _quiet(self, since: float, *keys: str) -> float:
        """s of sim time since ``since`` (s), or 0 during a stall.

        0 while the wall clock has moved less than ``stall_tolerance`` since the newest of ``keys``
        was heard: a stall, not silence.
        """
        age = self._t - since
        walls = [self._walls[k] for k in keys if k in self._walls]
        stalled = bool(walls) and self._wall - max(walls) < self.config.stall_tolerance
        return 0.0 if stalled else age

    def _link_quiet(self) -> bool:
        return any(
            self._quiet(t, f"link:{kind}") > self.config.link_timeout
            for kind, t in self._link.items()
        )

    def _link_reason(self) -> str:
        quiet = {
            "imu": "/surface/imu",
            "interpreter": "/surface/interpreter/status",
        }
        for kind, t in self._link.items():
            age = self._t - t
            if self._quiet(t, f"link:{kind}") > self.config.link_timeout:
                return (
                    f"link lost: no {quiet.get(kind, kind)} for {age:.2f} s "
                    f"(link_timeout {self.config.link_timeout:g} s)"
                )
        return ""

    def _sensor_trouble(self, mode: Mode, *, now_only: bool) -> str:
        """Why a sensor ``mode`` needs is unusable ("" when none is).

        ``now_only``: invalid at all (a request), else invalid or silent for the timeout.
        """
        limit = self.config.sensor_timeout
        for name in _NEEDS[mode]:
            s = self._sensors.get(name)
            if s is None:
                # Never heard: silent since the mode started (the IMU is the link's).
                quiet = self._quiet(self._mode_since, "mode")
                if not now_only and name != "imu" and quiet > limit:
                    return f"sensor invalid: no {name} for {self._t - self._mode_since:.2f} s"
                continue
            if s.invalid_since is not None:
                age = self._t - s.invalid_since
                if now_only or age > limit:
                    return (
                        f"sensor invalid: {name} not finite for {age:.2f} s "
                        f"(sensor_timeout {limit:g} s)"
                    )
            elif not now_only and name != "imu" and s.last_heard is not None:
                since = max(s.last_heard, self._mode_since)
                if self._quiet(since, f"sensor:{name}", "mode") > limit:
                    return f"sensor invalid: no {name} for {self._t - since:.2f} s"
        return ""

    def _fall_back(self, reason: str, *, hold: bool) -> None:
        self._fallback_reason = reason
        self._fallback_time = self._t
        self._holding_zero = hold
        self._teleop_neutral = False
        self._set_mode(Mode.MANUAL, "fallback" if hold else INTERVENTION)

    def _set_mode(self, mode: Mode, owner: str) -> None:
        self.mode = mode
        self.owner = owner
        self._mode_since = self._t
        self._mode_fresh = True
        self._heard("mode")
        self._routes = self._in_force(mode)
        self._health = {}
        # A demand from before the change is not the new mode's: each source starts afresh.
        self._demands = {k: v for k, v in self._demands.items() if k == TELEOP}
        self._touch()

    def _touch(self) -> None:
        self._published_link_ok = self.link_ok()
        self._version += 1

    def _answer(self, accepted: bool, reason: str, name: str, who: str) -> Answer:
        word = "accepted" if accepted else "refused"
        self.note_request(f"mode {name} by {who}: {word}: {reason}")
        return Answer(accepted, reason, self.mode)


def control_section(
    control: Mapping[str, Any] | None, mode: str, source: str, default_control: bool
) -> tuple[Mapping[str, Any], bool]:
    """The control section a node of ``mode`` runs, and whether it is the scenario's own.

    Raises:
        ConfigError: no section, or one of another mode, unless ``default_control``.
    """
    if control:
        # control_from_mapping checks the section's mode itself; it defaults to orientation.
        scenario_mode = str(control.get("mode", DEFAULT_CONTROL_MODE))
        if scenario_mode == mode:
            return control, True
        if not default_control:
            raise ConfigError(
                "control.mode", f"must be {mode} for this node", scenario_mode, source=source
            )
    elif not default_control:
        raise ConfigError(
            "control",
            "is required (this node runs the scenario's control section)",
            MISSING,
            source=source,
        )
    return {"mode": mode}, False
