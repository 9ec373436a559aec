"""The fault campaign (issue 14.2): the faults, what the graph must do about each, the verdict.

Plain logic, no processes: ``nodes/fault_campaign.py`` (``scripts/faults.sh``) starts the
graph, injects each fault and records what it saw as a :class:`Record`; :func:`judge` turns a
record into a :class:`Verdict` against the fault's :class:`Expectation`, and :func:`table`
makes the summary (docs/reliability.md is its output).

A **run** is one start of the graph with one or more faults, injected one at a time: each fault
has its window of sim time, from its injection to the next one (or the end), and the graph is
brought back between them (a killed node restarted, a stopped one continued, the network
healed, then the mode asked for again), so that every fault meets a graph in its normal state.

What every fault is judged on, whatever it is (the campaign's invariants):

* every thrust the interpreter sends on ``/vehicle/thruster_command`` and every thrust the
  simulator applies (``/sim/state``) is finite and within the thruster's limits;
* no node writes a Python traceback, and every node still up at the end exits with code 0;
* on a clean stop the bag has every message the campaign's own observer heard on the topics
  it compares (the recorder's loss on a SIGKILL is bounded in the README: one flush period),
  but for what no recorder can have (:func:`bag_shortfall`): a restarted publisher's first
  messages, sent before discovery matched it to the recorder, and a killed one's last, which
  it sent to some readers only.

What each fault adds (:func:`expect`): the supervisor's fallback and its reason, the thrusters'
stop (the interpreter's watchdog when the surface's commands stop; the drives' own failsafe
when the interpreter dies), the mode accepted again once the cause is gone, or nothing at all
(the graph rides through).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum

__all__ = [
    "MODES",
    "Expectation",
    "Fault",
    "FaultClass",
    "Record",
    "Run",
    "Verdict",
    "bag_shortfall",
    "campaign",
    "expect",
    "judge",
    "soak",
    "table",
]


class FaultClass(StrEnum):
    """The issue's four classes of fault; CI runs one case of each."""

    PROCESS = "process"  # SIGKILL, SIGSTOP/SIGCONT of a node
    NETWORK = "network"  # partition, loss, rate limit, the link's delay
    VALUE = "value"  # bad values on topics and services
    SENSOR = "sensor"  # the sonar blind or stuck


MODES: dict[str, str] = {
    "orientation": "orientation_step",
    "position": "position_step",
    "bottom_follow": "bottom_follow_step_up",
    "alvin_autopilot": "alvin_ramps",
    "manual": "position_step",
}
"""The closed-loop scenario each mode is tried on (manual: position_step's graph with the
supervisor started in manual and the campaign's joystick on ``/joy``)."""

CONTROLLERS: dict[str, str] = {
    "orientation": "orientation_controller",
    "position": "position_controller",
    "bottom_follow": "bottom_follower",
    "alvin_autopilot": "alvin_autopilot",
}

# The graph's time-outs (s of sim time), their defaults: core/supervisor.SupervisorConfig,
# core/interpreter.InterpreterConfig, the simulator's drives (thruster_timeout).
SOURCE_TIMEOUT = 1.0
LINK_TIMEOUT = 1.5
WATCHDOG_TIMEOUT = 1.0
DRIVE_TIMEOUT = 1.0
STOP_WALL_S = 3.0
"""How long a SIGSTOP lasts (s of wall time): longer than the campaign's ``sync_timeout`` (2 s),
so that the world goes on without the stopped node and its absence is felt."""

SILENT = "dropped without a word"
"""The verdict's note on a bad message no node logged a refusal of."""
VALUE_KINDS = ("nan", "inf", "huge", "frame", "stale", "future", "length")
"""NaN, Inf and 1e30 in the message's numbers, a wrong ``header.frame_id``, a stamp 10 s old,
a stamp 1e6 s ahead, arrays of the wrong length (where the message has arrays)."""


@dataclass(frozen=True)
class Fault:
    """One fault.

    Args:
        mode: the mode it is tried in (a key of :data:`MODES`).
        kind: ``kill``, ``stop`` (a node); ``partition``, ``loss``, ``rate`` (the tether between
            the two hosts), ``delay`` (the link node's own latency); ``value`` (a bad message or
            service request); ``blind``, ``stuck`` (a sonar).
        target: the node, ``tether``, the topic or service, or the sonar.
        amount: partition/blind/stuck s of sim time, loss %, rate kbit/s, delay s.
        value: for ``value``: one of :data:`VALUE_KINDS`.
    """

    mode: str
    kind: str
    target: str
    amount: float = 0.0
    value: str = ""

    @property
    def klass(self) -> FaultClass:
        """The class CI picks one case of."""
        if self.kind in ("kill", "stop"):
            return FaultClass.PROCESS
        if self.kind in ("partition", "loss", "rate", "delay"):
            return FaultClass.NETWORK
        if self.kind == "value":
            return FaultClass.VALUE
        return FaultClass.SENSOR

    @property
    def name(self) -> str:
        """``mode/kind/target[/value][/amount]``, unique in the campaign (a test id)."""
        parts = [self.mode, self.kind, self.target.strip("/").replace("/", ".")]
        if self.value:
            parts.append(self.value)
        if self.amount:
            parts.append(f"{self.amount:g}")
        return "/".join(parts)


@dataclass(frozen=True)
class Run:
    """One start of the graph and the faults injected in it, one after another.

    Args:
        mode: the mode (a key of :data:`MODES`).
        faults: in order.
        pacing: ``sync`` (results repeat) or ``realtime`` (network faults: a partition is a
            matter of wall time).
        two_hosts: the graph split over network namespaces (network faults).
        link_latency: s, the link node's fixed extra delay (the ``delay`` fault).
        window: s of sim time given to each fault before the next.
    """

    mode: str
    faults: tuple[Fault, ...]
    pacing: str = "sync"
    two_hosts: bool = False
    link_latency: float = 0.0
    window: float = 8.0

    @property
    def scenario(self) -> str:
        """The shipped scenario of the run's mode."""
        return MODES[self.mode]

    @property
    def name(self) -> str:
        """``mode/kinds/first target`` (``--only`` matches it)."""
        kinds = sorted({f.kind for f in self.faults})
        target = self.faults[0].target.strip("/").replace("/", ".") if self.faults else ""
        return f"{self.mode}/{'+'.join(kinds)}/{target}"


def nodes_of(mode: str) -> list[str]:
    """The graph's processes in ``mode`` (run.sh's graph with the bag recorder)."""
    controller = [CONTROLLERS[mode]] if mode in CONTROLLERS else []
    return [
        "link",
        "thruster_interpreter",
        "supervisor",
        *controller,
        "teleop",
        "bag_record",
        "simulator",
    ]


def value_targets(mode: str) -> list[str]:
    """Every command, set-point and sensor topic and every service of ``mode``'s graph."""
    common = [
        "/surface/teleop/body_command",
        "/surface/body_command",
        "/vehicle/body_command",
        "/vehicle/thruster_command",
        "/vehicle/imu",
        "/surface/imu",
        "/vehicle/depth",
        "/surface/depth",
        "/surface/position_fix",
        "/joy",
        "/surface/supervisor/set_mode",
        "/surface/supervisor/set_setpoint",
    ]
    if mode in CONTROLLERS:
        common.insert(1, f"/surface/{mode}/body_command")
    if mode in ("bottom_follow", "alvin_autopilot"):
        common.append(
            "/surface/sonar/A" if mode == "bottom_follow" else "/surface/sonar_ping/sweep"
        )
    return common


def _value_faults(mode: str) -> tuple[Fault, ...]:
    return tuple(Fault(mode, "value", t, value=v) for t in value_targets(mode) for v in VALUE_KINDS)


def campaign(profile: str = "full") -> list[Run]:
    """The campaign's runs: ``full`` (every fault of the issue) or ``ci`` (one of each class).

    Raises:
        ValueError: an unknown profile.
    """
    if profile == "ci":
        return [
            Run("position", (Fault("position", "kill", "supervisor"),)),
            Run(
                "position",
                (Fault("position", "partition", "tether", 3.0),),
                pacing="realtime",
                two_hosts=True,
            ),
            Run(
                "position",
                tuple(
                    Fault("position", "value", t, value=v)
                    for t, v in (
                        ("/vehicle/body_command", "nan"),
                        ("/vehicle/thruster_command", "huge"),
                        ("/surface/imu", "frame"),
                        ("/surface/supervisor/set_setpoint", "inf"),
                    )
                ),
            ),
            Run("bottom_follow", (Fault("bottom_follow", "blind", "all", 10.0),), window=25.0),
        ]
    if profile != "full":
        raise ValueError(f"--profile: {profile!r} is not 'ci' or 'full'")
    runs: list[Run] = []
    for mode in MODES:
        for node in nodes_of(mode):
            # A kill in sync: the node is gone, and what follows is fixed in sim time. A stop
            # in realtime: it is a stalled computer, a matter of wall time (in sync the world
            # would wait for it, and whether it goes on without it depends on the moment).
            runs.append(Run(mode, (Fault(mode, "kill", node),)))
            runs.append(Run(mode, (Fault(mode, "stop", node),), pacing="realtime"))
        runs.append(
            Run(
                mode,
                tuple(Fault(mode, "partition", "tether", s) for s in (0.5, 3.0, 30.0))
                + tuple(Fault(mode, "loss", "tether", p) for p in (5.0, 20.0, 50.0))
                + (Fault(mode, "rate", "tether", 64.0),),
                pacing="realtime",
                two_hosts=True,
                window=40.0,
            )
        )
        runs.append(Run(mode, (Fault(mode, "delay", "link", 2.0),), link_latency=2.0))
        runs.append(Run(mode, _value_faults(mode), window=3.0))
    for mode in ("bottom_follow", "alvin_autopilot"):
        runs.append(
            Run(mode, tuple(Fault(mode, k, "all", 10.0) for k in ("blind", "stuck")), window=25.0)
        )
    return runs


SOAK_FAULTS: tuple[tuple[str, str, str], ...] = (
    ("kill", "position_controller", ""),
    ("value", "/vehicle/body_command", "nan"),
    ("kill", "thruster_interpreter", ""),
    ("value", "/surface/imu", "frame"),
    ("kill", "link", ""),
    ("value", "/surface/depth", "huge"),
    ("kill", "teleop", ""),
    ("value", "/vehicle/thruster_command", "inf"),
    ("kill", "supervisor", ""),
    ("value", "/surface/position_fix", "stale"),
)
"""(kind, target, value) of the soak's faults, in turn (issue 14.4): kills and bad messages,
whose reactions are fixed in sim time (the soak runs in sync; SIGSTOP is the campaign's, in
realtime)."""

SOAK_MEMORY_MIB = 20.0
"""MiB a node's memory may grow over the soak (issue 14.4)."""


def soak(hours: float = 2.0, every: float = 300.0) -> Run:
    """The soak: ``position_step`` for ``hours`` of sim time in sync, a fault every ``every`` s.

    The first comes after a few seconds, the others in turn from :data:`SOAK_FAULTS`; recorded.

    Raises:
        ValueError: hours or every not > 0, or fewer than one fault in the run.
    """
    if not (hours > 0.0 and every > 0.0 and math.isfinite(hours) and math.isfinite(every)):
        raise ValueError(f"--soak {hours!r} and --every {every!r} must be > 0")
    n = int(hours * 3600.0 // every)
    if n < 1:
        raise ValueError(f"--soak: {hours:g} h holds no fault every {every:g} s")
    faults = tuple(
        Fault("position", kind, target, value=value)
        for kind, target, value in (SOAK_FAULTS[i % len(SOAK_FAULTS)] for i in range(n))
    )
    return Run("position", faults, window=every)


@dataclass(frozen=True)
class Expectation:
    """What the graph must do about a fault (beyond the invariants).

    Args:
        fallback: the reason the supervisor must fall back with (its prefix), ``None``: no
            fallback may happen in the fault's window, ``"any"``: either.
        within: s of sim time after the injection by which the fallback (or the stop) comes.
        thrust_stop: the applied thrust must reach zero within ``within`` (the watchdog or the
            drives' failsafe).
        recover: the mode is asked for again once the cause is gone and must be accepted.
        text: the reaction in words (docs/reliability.md).
    """

    fallback: str | None
    within: float
    thrust_stop: bool
    recover: bool
    text: str


def _recorder_loss(fault: Fault) -> str:
    if fault.target != "bag_record":
        return ""
    if fault.kind == "kill":
        return (
            "; the bag, recovered, lacks nothing older than 2 s of wall time (README: "
            "flush_period 1 s + the recorder's lag)"
        )
    return "; nothing lost at the clean stop"


KILL_TAIL_WALL_S = 1.0
"""s of wall time around a publisher's SIGKILL in which what the observer heard from it may be
missing from the bag: DDS sends a sample to each matched reader in turn, and a writer killed
between two of them leaves the rest without it."""


def _incarnations(
    heard: Sequence[tuple[int, float, float]],
) -> list[list[tuple[int, float, float]]]:
    """``heard`` cut where the sequence number goes back: a restarted sender counts from 1."""
    out: list[list[tuple[int, float, float]]] = []
    for item in heard:
        if not out or item[0] < out[-1][-1][0]:
            out.append([])
        out[-1].append(item)
    return out


def bag_shortfall(
    heard: Sequence[tuple[int, float, float]],
    recorded: Iterable[tuple[int, float]],
    kills: Sequence[float] = (),
) -> int:
    """Messages the observer heard that the bag lacks, of one topic with one publisher.

    Args:
        heard: ``(seq, stamp s, wall s received)`` in the order heard (``seq`` 0 for a topic
            without one); a message is its ``(seq, stamp)``.
        recorded: the bag's ``(seq, stamp)`` of the topic.
        kills: wall times the publisher was SIGKILLed.

    A restarted publisher (its ``seq`` starts again) owes the bag nothing before the bag's first
    message of it: those went out before discovery had matched it to the recorder, which no
    recorder can have (DDS's volatile durability; rosbag2 is no different). A killed one owes
    nothing after the bag's last message of it that the observer heard within
    :data:`KILL_TAIL_WALL_S` of the kill. Every other hole counts, and so does all of a
    publisher's life of which the bag has nothing, and anything the first one sent.
    """
    have = set(recorded)
    missing = 0
    for k, life in enumerate(_incarnations(heard)):
        got = [(seq, stamp) in have for seq, stamp, _w in life]
        if not any(got):
            missing += len(life)
            continue
        first = got.index(True) if k > 0 else 0
        last = len(got) - 1 - got[::-1].index(True)
        tail = [
            w for (_s, _t, w), g in zip(life[last + 1 :], got[last + 1 :], strict=True) if not g
        ]
        missing += sum(1 for g in got[first : last + 1] if not g)
        missing += sum(
            1 for w in tail if not any(abs(w - kill) <= KILL_TAIL_WALL_S for kill in kills)
        )
    return missing


def expect(fault: Fault) -> Expectation:
    """The reaction :func:`judge` asserts for ``fault`` (docs/reliability.md's column)."""
    want = _expect(fault)
    if fault.mode == "manual" and want.fallback not in (None, "any"):
        # In manual there is no mode to fall back from: the rest of the reaction stands.
        return replace(
            want,
            fallback=None,
            text=want.text.split("; ", 1)[-1] + " (in manual: no mode to fall back from)",
        )
    return want


def _expect(fault: Fault) -> Expectation:
    auto = fault.mode != "manual"
    slack = 0.5  # s of sim time: a round or two, and the kill landing inside one
    if fault.kind in ("kill", "stop"):
        node = fault.target
        if node == CONTROLLERS.get(fault.mode):
            reason = f"silent: {fault.mode}"
            return Expectation(
                reason,
                SOURCE_TIMEOUT + slack,
                False,
                True,
                f"falls back `{reason}` at the last demand + "
                f"{SOURCE_TIMEOUT:g} s; mode accepted again",
            )
        if node == "supervisor":
            return Expectation(
                "any",
                WATCHDOG_TIMEOUT + slack,
                True,
                True,
                f"watchdog: thrusters to zero {WATCHDOG_TIMEOUT:g} s after the "
                "last command; the restarted supervisor is in manual and "
                "accepts the mode",
            )
        if node == "link":
            return Expectation(
                "link lost",
                LINK_TIMEOUT + slack,
                True,
                True,
                f"falls back `link lost` ({LINK_TIMEOUT:g} s); watchdog stops "
                "the thrusters; mode accepted again",
            )
        if node == "thruster_interpreter":
            return Expectation(
                "link lost",
                LINK_TIMEOUT + slack,
                True,
                True,
                f"the drives' failsafe zeroes thrust {DRIVE_TIMEOUT:g} s after "
                f"the last command; falls back `link lost` "
                "(no interpreter status); mode accepted again",
            )
        if node == "simulator" and fault.kind == "kill":
            return Expectation(
                None, 0.0, False, False, "the world is gone: every other node stays up and exits 0"
            )
        return Expectation(
            None,
            0.0,
            False,
            False,
            "rides through: no fallback" + _recorder_loss(fault),
        )
    if fault.kind == "partition":
        if fault.amount < LINK_TIMEOUT:
            return Expectation(None, 0.0, False, False, "rides through: no fallback")
        return Expectation(
            "link lost",
            LINK_TIMEOUT + 1.0,
            True,
            True,
            "falls back `link lost`; watchdog stops the thrusters; mode "
            "accepted again after the heal",
        )
    if fault.kind == "loss":
        if fault.amount <= 20.0:
            return Expectation(None, 0.0, False, False, "rides through: no fallback")
        return Expectation(
            "any", 0.0, False, True, "rides through or falls back `link lost`; mode accepted after"
        )
    if fault.kind == "rate":
        return Expectation(
            "link lost",
            10.0,
            False,
            True,
            "falls back `link lost` (the graph cannot get through); mode accepted again after",
        )
    if fault.kind == "delay":
        return Expectation(
            "link lost" if auto else None,
            30.0,
            auto,
            False,
            "everything older than the time-outs: commands refused as stale, "
            "thrusters stopped; falls back `link lost`",
        )
    if fault.kind == "value":
        if fault.target.endswith(("set_mode", "set_setpoint")):
            return Expectation(None, 0.0, False, False, "refused with a reason")
        return Expectation(
            None,
            0.0,
            False,
            False,
            "never reaches a thruster, no fallback; its first reader "
            "refuses it (with a reason, where it says one)",
        )
    # The sonar: bottom following (no echo) climbs to find the bottom or falls back.
    return Expectation(
        "any",
        0.0,
        False,
        True,
        "keeps clearance or falls back (`clearance`, `trouble`); mode accepted again after",
    )


@dataclass
class Record:
    """What the campaign saw of one fault's window (s of sim time).

    Args:
        start: the injection's sim time.
        end: the window's end.
        commands: (t, thrusts) of the interpreter's thruster commands (injected ones removed).
        applied: (t, thrusts, depth) of ``/sim/state``.
        status: (t, mode, last_fallback_reason, last_fallback_time) of the supervisor.
        requests: (what, accepted, reason) of the campaign's requests (the mode again, an
            injected service call).
        limits: (max reverse, max forward) N per thruster.
        lag: s, the slowest thruster's time constant (the applied thrust decays with it).
        tracebacks: node -> the first traceback line seen in its log.
        exits: node -> exit code of processes that ended unasked (None: still up).
        lost: messages on the compared topics the bag lacks at the end (None: not compared).
        held: s of sim time the world went on while the node was stopped (SIGSTOP only).
        refused: the log line of the node that refused an injected message ("" none found).
    """

    start: float
    end: float
    commands: list[tuple[float, Sequence[float]]] = field(default_factory=list)
    applied: list[tuple[float, Sequence[float], float]] = field(default_factory=list)
    status: list[tuple[float, str, str, float]] = field(default_factory=list)
    requests: list[tuple[str, bool, str]] = field(default_factory=list)
    limits: Sequence[tuple[float, float]] = ()
    lag: float = 0.0
    tracebacks: dict[str, str] = field(default_factory=dict)
    exits: dict[str, int | None] = field(default_factory=dict)
    lost: int | None = None
    refused: str = ""
    held: float | None = None


@dataclass(frozen=True)
class Verdict:
    """The judgement of one fault.

    Args:
        fault: the fault.
        expected: what was asserted.
        leaks: what went wrong, one sentence each (empty: handled).
        react: s of sim time from the injection to the fallback or the thrusters' stop.
        depth_lost: m, the largest depth change in the window.
        lost: messages the bag lacks (None: not compared).
        seen: what happened, in one line.
    """

    fault: Fault
    expected: Expectation
    leaks: tuple[str, ...]
    react: float | None
    depth_lost: float
    lost: int | None
    seen: str

    @property
    def handled(self) -> bool:
        """Nothing leaked."""
        return not self.leaks


def _thrust_leaks(
    label: str, rows: Iterable[tuple[float, Sequence[float]]], limits: Sequence[tuple[float, float]]
) -> list[str]:
    for t, thrust in rows:
        for i, f in enumerate(thrust):
            low, high = limits[i] if i < len(limits) else (math.inf, math.inf)
            if not math.isfinite(f) or not -low * (1 + 1e-9) <= f <= high * (1 + 1e-9):
                return [f"{label} thrust[{i}] = {f!r} at {t:.3f} s (limits -{low:g}..{high:g})"]
        if len(limits) and len(thrust) != len(limits):
            return [f"{label} has {len(thrust)} thrusts at {t:.3f} s, the vehicle {len(limits)}"]
    return []


def _fallbacks(rec: Record) -> list[tuple[float, str]]:
    """(time, reason) of each fallback that happened in the window."""
    seen: dict[float, str] = {}
    for _t, _mode, reason, when in rec.status:
        if reason and rec.start <= when <= rec.end:
            seen.setdefault(when, reason)
    return sorted(seen.items())


def _thrust_stopped(rec: Record) -> tuple[float, float] | None:
    """When the thrusters were stopped, and the allowance for how it was seen (None: never).

    Either the interpreter's command all zero (its watchdog: seen at once), or the applied
    thrust within 1 % of the limits (the drives' failsafe, with no command to see): a
    first-order lag of time constant ``lag`` takes ln(100) ``lag`` to bring full thrust to 1 %,
    so that much is allowed on top of the expected time.
    """
    seen: list[tuple[float, float]] = []
    for t, thrust in rec.commands:
        if t >= rec.start and not any(thrust):
            seen.append((t, 0.0))
            break
    for t, thrust, _z in rec.applied:
        small = [
            abs(f) <= 0.01 * max(rec.limits[i]) if i < len(rec.limits) else abs(f) < 1e-9
            for i, f in enumerate(thrust)
        ]
        if t >= rec.start and all(small):
            seen.append((t, math.log(100.0) * rec.lag))
            break
    # Whichever shows the stop earliest once its allowance is taken off.
    return min(seen, key=lambda s: s[0] - s[1]) if seen else None


def judge(fault: Fault, rec: Record) -> Verdict:
    """The verdict on ``fault`` from what was seen in its window."""
    want = expect(fault)
    if fault.kind == "stop" and rec.held is not None and rec.held < want.within:
        # In sync the world waits for a stopped participant (and its readers for its
        # messages) until their sync_timeout: the graph stood still with it, and no time-out of
        # sim time can have run out. Nothing is owed but the invariants.
        want = Expectation(
            None if want.fallback is None else "any",
            want.within,
            False,
            want.recover,
            f"the world waited for it ({rec.held:.2f} s of sim time went by): rides through",
        )
    leaks = _thrust_leaks("/vehicle/thruster_command", rec.commands, rec.limits)
    leaks += _thrust_leaks("/sim/state", ((t, th) for t, th, _z in rec.applied), rec.limits)
    leaks += [f"{node} wrote a traceback: {line}" for node, line in rec.tracebacks.items()]
    leaks += [
        f"{node} exited with code {code} unasked"
        for node, code in rec.exits.items()
        if code is not None
    ]
    falls = _fallbacks(rec)
    react: float | None = None
    seen = []
    if falls:
        when, reason = falls[0]
        react = when - rec.start
        seen.append(f"fell back at +{react:.2f} s: {reason}")
    if want.fallback is None and falls:
        leaks.append(f"fell back unexpectedly: {falls[0][1]}")
    elif want.fallback not in (None, "any"):
        hit = [(w, r) for w, r in falls if r.startswith(want.fallback)]
        if not hit:
            leaks.append(f"no fallback `{want.fallback}` (saw {[r for _w, r in falls] or 'none'})")
        elif hit[0][0] - rec.start > want.within:
            leaks.append(
                f"fell back `{want.fallback}` {hit[0][0] - rec.start:.2f} s after, "
                f"later than {want.within:g} s"
            )
    if want.thrust_stop:
        stopped = _thrust_stopped(rec)
        if stopped is None:
            leaks.append("the thrusters never stopped")
        else:
            stop, allowance = stopped
            how = "thrust zero" if allowance == 0.0 else "thrust below 1 %"
            seen.append(f"{how} at +{stop - rec.start:.2f} s")
            react = stop - rec.start if react is None else min(react, stop - rec.start)
            if stop - rec.start > want.within + allowance:
                leaks.append(
                    f"the thrusters stopped {stop - rec.start:.2f} s after, later than "
                    f"{want.within + allowance:g} s"
                )
    for what, ok, reason in rec.requests:
        injected = what.startswith("injected")
        if injected and ok:
            leaks.append(f"{what} was accepted")
        elif injected:
            seen.append(f"refused: {reason}")
        elif want.recover and not ok:
            leaks.append(f"{what} refused after the cause was gone: {reason}")
        elif ok:
            seen.append(f"{what} accepted")
    if want.recover and not any(not w.startswith("injected") for w, _ok, _r in rec.requests):
        leaks.append("the mode was never asked for again")
    if rec.lost:
        leaks.append(f"the bag lacks {rec.lost} messages at the clean stop")
    if fault.kind == "value" and not fault.target.endswith(("set_mode", "set_setpoint")):
        # What must be done about a bad message is the invariants (it never reaches a thruster,
        # nothing falls over, no spurious fallback); that a node also says so is counted apart
        # (``silent``), a finding rather than a leak.
        seen.append(rec.refused or SILENT)
    depths = [z for t, _th, z in rec.applied if math.isfinite(z)]
    depth_lost = max(depths) - min(depths) if depths else 0.0
    return Verdict(
        fault,
        want,
        tuple(leaks),
        react,
        depth_lost,
        rec.lost,
        "; ".join(seen) or "nothing happened",
    )


def table(verdicts: Sequence[Verdict]) -> str:
    """The campaign's summary as a Markdown table, then the counts."""
    rows = ["| fault | expected | measured | handled |", "|---|---|---|---|"]
    for v in verdicts:
        react = "" if v.react is None else f"react {v.react:.2f} s; "
        lost = "" if v.lost is None else f"; bag lost {v.lost}"
        measured = f"{react}depth {v.depth_lost:.2f} m{lost}; {v.seen}"
        verdict = "yes" if v.handled else "**no**: " + "; ".join(v.leaks)
        rows.append(f"| `{v.fault.name}` | {v.expected.text} | {measured} | {verdict} |")
    handled = sum(v.handled for v in verdicts)
    silent = sum(SILENT in v.seen for v in verdicts)
    rows.append("")
    rows.append(
        f"faults tried {len(verdicts)}, handled {handled}, leaked {len(verdicts) - handled}"
        + (f" (bad messages dropped without a word: {silent})" if silent else "")
    )
    return "\n".join(rows)
