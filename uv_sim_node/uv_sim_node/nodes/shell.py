"""The shell every node of both packages runs in: its lifecycle, parameters, QoS and executor.

``run_node`` is every executable's ``main``: the rclpy lifecycle, the signals (a stop is a
flag the spin loop sees within one wait), errors as one line and an exit code, the bounded
teardown. The rest: the ``scenario`` parameter, number parameters with their checks, the QoS
profiles and the executor every node spins on. (uv_control_nodes' nodes use it too: it lives
here because that package depends on this one.)
"""

from __future__ import annotations

import cProfile
import faulthandler
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from uv_sim_node.core.errors import ConfigError, ModelError

if TYPE_CHECKING:
    from uv_sim_node.core.scenario import Scenario

# Deep queues: this shared VM freezes for up to ~110 ms; a depth of 10 lost bursts of messages
# at 200 msg/s and up, a depth of 1000 did not (notes/ros2-from-wheels.md).
RELIABLE = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.RELIABLE
)
# Depth 1 for state where only the newest value matters (/clock, the newest thruster command):
# a backlog of old values would only make the reader act on the past.
LATEST = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE
)
LATCHED = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
SENSOR = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=50, reliability=ReliabilityPolicy.RELIABLE
)


def declare_scenario(node: Node) -> Scenario:
    """Declare the ``scenario`` parameter (a shipped name or a file) and load it.

    Raises:
        ConfigError: a bad scenario file (the caller logs it and exits with code 2).
    """
    # Imported here: the scenario module pulls in numba (~0.4 s warm, seconds under load), which
    # nodes without a scenario (bag_record, bag_play, console) should not pay for at start-up.
    from uv_sim_node.core.scenario import load_scenario  # noqa: PLC0415

    name = node.declare_parameter("scenario", "default").value
    return load_scenario(str(name))


def declare_float(
    node: Node, name: str, default: float, *, minimum: float | None = None, strict: bool = False
) -> float:
    """Declare a number parameter that accepts ``10`` as well as ``10.0`` from the command line.

    Raises:
        ConfigError: not a finite number, or below ``minimum`` (``strict``: not above it).
    """
    value = node.declare_parameter(
        name, float(default), ParameterDescriptor(dynamic_typing=True)
    ).value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, "must be a number", value)
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(name, "must be finite", value)
    if minimum is not None and (out <= minimum if strict else out < minimum):
        raise ConfigError(name, f"must be {'>' if strict else '>='} {minimum:g}", value)
    return out


def declare_int(node: Node, name: str, default: int, *, minimum: int = 0) -> int:
    """Declare an integer parameter (``3`` or ``3.0``), at least ``minimum``.

    Raises:
        ConfigError: not a whole number, or below ``minimum``.
    """
    value = node.declare_parameter(
        name, int(default), ParameterDescriptor(dynamic_typing=True)
    ).value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise ConfigError(name, "must be a whole number", value)
    if int(value) < minimum:
        raise ConfigError(name, f"must be >= {minimum}", value)
    return int(value)


def make_executor(node: Node, *, events: bool = True) -> Executor:
    """The executor a node of the graph runs on.

    The default is the SingleThreadedExecutor. rclpy's experimental EventsExecutor halves the
    CPU and the graph's command latency (p50 2.4 ms against 4.1 ms here, under load), but in
    these wheels it is not fit to ship: its ``spin()`` never runs a callback, its ``spin_once``
    overruns short timeouts, and on SIGINT a node on it exited with code 1 in 1 of 5 tries and
    hung in another (measured 2026-12-12). ``events=True`` is kept for experiments.
    Nodes use no sim-time timers (they fall behind above real time): they tick on ``/clock``.
    """
    executor: Executor = (
        EventsExecutor(context=node.context)
        if events
        else SingleThreadedExecutor(context=node.context)
    )
    executor.add_node(node)
    return executor


def spin(
    node: Node,
    *,
    done: Callable[[], bool] = lambda: False,
    timeout: Callable[[], float] = lambda: 0.1,
    events: bool = True,
) -> None:
    """Serve callbacks until shutdown (Ctrl-C, SIGTERM) or ``done()``.

    Args:
        done: checked between callbacks.
        timeout: s, how long one wait for a callback may take (a node with its own pacing,
            like the simulator, returns the time to its next step).
    """
    executor = make_executor(node, events=events)
    while rclpy.ok(context=node.context) and not done() and not _stop_requested:
        executor.spin_once(timeout_sec=timeout())


NodeT = TypeVar("NodeT", bound=Node)

TEARDOWN_TIMEOUT = 1.0  # s of wall time the middleware's teardown may take after a clean stop
TEARDOWN_HUNG = 128 + signal.SIGALRM  # the exit status (shell) when it took longer

# SIGINT and SIGTERM only set this flag; the spin loop sees it within one wait (<= 0.1 s) and the
# node then shuts down in order. rclpy's own handlers shut the context down from inside a
# signal, racing publishes and wait sets, and a node on them was seen to hang on SIGINT.
_stop_requested = False


def stop_requested() -> bool:
    """True once SIGINT or SIGTERM has asked this process to stop."""
    return _stop_requested


def _request_stop(signum: int, frame: object) -> None:
    global _stop_requested  # noqa: PLW0603  (the one process-wide stop flag)
    _stop_requested = True


def _interrupt(signum: int, frame: object) -> None:
    # While the node is being made (imports, files, numba's cache: seconds on a loaded
    # machine) nothing is running that a stop could corrupt: stop at once.
    raise KeyboardInterrupt


def _run_profiled(name: str, node: NodeT, run: Callable[[NodeT], None]) -> None:
    """``run(node)``; with ``UV_PROFILE_DIR`` set, under cProfile into ``DIR/<name>.prof`` (for
    developers: where a node's CPU goes, e.g. per sync round)."""
    folder = os.environ.get("UV_PROFILE_DIR", "")
    if not folder:
        run(node)
        return
    profile = cProfile.Profile(time.process_time)
    profile.enable()
    try:
        run(node)
    finally:
        profile.disable()
        profile.dump_stats(str(Path(folder) / f"{name}.prof"))


def run_node(
    name: str,
    make: Callable[[], NodeT],
    run: Callable[[NodeT], None] = spin,
    args: list[str] | None = None,
    *,
    exit_process: bool = True,
) -> int:
    """The lifecycle every executable shares; errors become one line and an exit code here.

    Args:
        name: the executable's name, for messages.
        make: builds the node (reads and validates its parameters).
        run: serves it until it is done or shut down (default: :func:`spin`).
        args: command-line arguments for rclpy (default: ``sys.argv``).
        exit_process: end the process with the code once the node is torn down (an
            executable's ``main``), rather than return it.

    Returns:
        0 after a clean stop (end, Ctrl-C, SIGTERM); 2 for a bad file or parameter (including
        a ``-p`` value of the wrong type); 3 when the model cannot go on (e.g. pitch at 90 deg).
    """
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    # A node that does not stop: run.sh sends SIGUSR1 before SIGKILL, and the stacks of all its
    # threads go to its log (a teleop hung once in 3 fresh-clone CI runs; where, unknown).
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    node: NodeT | None = None
    code = 0
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except RuntimeError as exc:
            # rcl could not parse the command line (a -p value that is not YAML, such as a
            # list of unquoted strings with colons): the user's error, not a clean exit 0.
            raise ConfigError(
                "--ros-args",
                "cannot be parsed (a -p value must be YAML)",
                " ".join(str(exc).split()),
            ) from exc
        node = make()
        # From here a stop only sets a flag: the spin loop sees it within one wait and the node
        # stops in order (its bag closed, its last messages out).
        signal.signal(signal.SIGINT, _request_stop)
        signal.signal(signal.SIGTERM, _request_stop)
        if not _stop_requested:
            _run_profiled(name, node, run)
    except (ConfigError, InvalidParameterTypeException) as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        code = 2
    except ModelError as exc:
        print(f"{name}: model error: {exc}", file=sys.stderr)
        code = 3
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # SIGINT/SIGTERM shut the context down from rclpy's signal handler, asynchronously: a
        # publish or a wait set in flight then fails with RCLError. That is a clean stop; any
        # error while the context is still up is a real one.
        if rclpy.ok():
            raise
    finally:
        # The node's work is done here (a bag is closed in its run). Fast DDS has been seen to
        # hang in the teardown after a clean stop (a thruster_interpreter, once in about four
        # fresh-clone CI runs: its SIGUSR1 stack was in Node.destroy_node, inside the
        # middleware, holding the GIL). Bound it: SIGALRM's default action ends the process,
        # with exit code 128 + 14, which run.sh and the test harness read as "stopped cleanly,
        # the middleware's teardown hung" (TEARDOWN_HUNG).
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C: the alarm still ends it
        signal.setitimer(signal.ITIMER_REAL, TEARDOWN_TIMEOUT)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        signal.setitimer(signal.ITIMER_REAL, 0.0)
    if exit_process:
        # Everything is done and closed: end here. The interpreter's own finalisation (module
        # teardown, the middleware's static destructors and threads) took another ~1 s, and up
        # to 3 s on a loaded machine, after the node had stopped (measured: done 0.05-0.2 s
        # after SIGINT, the process gone 0.8-3 s after it).
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code
