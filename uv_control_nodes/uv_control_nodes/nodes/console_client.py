"""The console's one-shot verbs: requests to the supervisor, and the graph's nodes and topics.

Each verb joins the graph (the ROS_DOMAIN_ID of the environment) as a short-lived node, does
its one thing and returns an exit code with the line to print; :mod:`uv_control_nodes.tools.console`
prints it. Codes: 0 accepted (or listed), 1 refused, 3 no graph (no supervisor answers, no
node is there).
"""

from __future__ import annotations

import importlib
import math
import os
import time
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from uv_control_nodes.core.console_model import (
    CONSOLE_PREFIX,
    SET_MODE_SERVICE,
    Request,
    is_console,
    message_rate,
)
from uv_msgs.srv import SetMode, SetSetpoint

ACCEPTED, REFUSED, NO_GRAPH = 0, 1, 3
SETTLE = 1.0  # s without a new node or topic before a listing is complete
SETTLE_MAX = 3.0  # s of listening past the asked wait, at most
# Any publisher matches a best-effort, volatile reader: counting never slows the graph down.
COUNTING = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


@dataclass(frozen=True)
class Outcome:
    """An exit code and what to tell the user (``error``: on stderr)."""

    code: int
    text: str
    error: bool = False


def domain_id() -> str:
    """The ROS domain this process joins (rclpy reads the same variable)."""
    return os.environ.get("ROS_DOMAIN_ID", "") or "0"


class _Session:
    """rclpy up for one verb, down again on exit (also after Ctrl-C)."""

    def __enter__(self) -> Node:
        rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.node: Node = rclpy.create_node(f"{CONSOLE_PREFIX}{os.getpid()}")
        return self.node

    def __exit__(self, *exc: object) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()


def _describe(request: Request) -> str:
    if request.service == SET_MODE_SERVICE:
        return f"mode {request.mode}"
    return f"set {request.mode} {list(request.values)}"


def call(request: Request, *, requester: str = "console", timeout: float = 5.0) -> Outcome:
    """Send ``request`` to the supervisor and wait (``timeout`` s wall) for its answer."""
    srv_type: Any = SetMode if request.service == SET_MODE_SERVICE else SetSetpoint
    with _Session() as node:
        client = node.create_client(srv_type, request.service)
        start = time.monotonic()
        if not client.wait_for_service(timeout_sec=timeout):
            others = sorted(n for _, n in _others(node) if not is_console(n))
            if others:
                return Outcome(
                    NO_GRAPH,
                    f"no supervisor offers {request.service} in the graph on "
                    f"ROS_DOMAIN_ID={domain_id()} (nodes: {', '.join(others)}; waited "
                    f"{timeout:g} s)",
                    error=True,
                )
            return Outcome(
                NO_GRAPH,
                f"the graph is not running: no supervisor offers {request.service} on "
                f"ROS_DOMAIN_ID={domain_id()} (waited {timeout:g} s)",
                error=True,
            )
        msg = srv_type.Request()
        msg.mode = request.mode
        msg.requester = requester
        if request.service != SET_MODE_SERVICE:
            msg.values = [float(v) for v in request.values]
        future = client.call_async(msg)
        left = max(0.1, timeout - (time.monotonic() - start))
        rclpy.spin_until_future_complete(node, future, timeout_sec=left)
        if not future.done() or future.result() is None:
            return Outcome(
                NO_GRAPH,
                f"no answer from {request.service} within {timeout:g} s "
                f"(ROS_DOMAIN_ID={domain_id()}): the supervisor is there but does not answer",
                error=True,
            )
        answer = future.result()
    what = _describe(request)
    in_force = f" (mode in force: {answer.mode})" if hasattr(answer, "mode") and answer.mode else ""
    reason = f": {answer.reason}" if answer.reason else ""
    if answer.accepted:
        return Outcome(ACCEPTED, f"accepted {what}{reason}{in_force}")
    return Outcome(REFUSED, f"refused {what}{reason}{in_force}")


def _spin_for(node: Node, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)


def _discover(node: Node, seconds: float) -> None:
    """Listen at least ``seconds``, and on while the graph still grows (up to SETTLE_MAX more).

    DDS discovery of a busy graph on a loaded machine can take longer than any fixed wait (a
    2-core VM with a 2x simulator and six processes starting missed two nodes in 1.5 s, and
    one of five probes of a quiet graph saw a node only after 1.4 s); a list is only given once
    no node or topic has appeared for SETTLE s.
    """
    start = time.monotonic()
    last_change, seen = start, (-1, -1)
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        found = (len(node.get_node_names()), len(node.get_topic_names_and_types()))
        if found != seen:
            seen, last_change = found, now
        if now - start >= seconds and now - last_change >= SETTLE:
            return
        if now - start >= seconds + SETTLE_MAX:
            return


def _others(node: Node) -> list[tuple[str, str]]:
    own = node.get_name()
    return sorted((ns, name) for name, ns in node.get_node_names_and_namespaces() if name != own)


def _full(ns: str, name: str) -> str:
    return f"{ns.rstrip('/')}/{name}"


def _no_nodes(seconds: float) -> Outcome:
    return Outcome(
        NO_GRAPH,
        f"the graph is not running: no nodes (but consoles) on ROS_DOMAIN_ID={domain_id()} "
        f"(listened {seconds:g} s)",
        error=True,
    )


def list_nodes(*, wait: float = 2.0, verbose: bool = False) -> Outcome:
    """The graph's nodes, one a line; ``verbose``: with what each publishes and subscribes to."""
    with _Session() as node:
        _discover(node, wait)
        others = _others(node)
        if not [n for _, n in others if not is_console(n)]:
            return _no_nodes(wait)
        lines = []
        for ns, name in others:
            lines.append(_full(ns, name))
            if verbose:
                pubs = node.get_publisher_names_and_types_by_node(name, ns)
                subs = node.get_subscriber_names_and_types_by_node(name, ns)
                lines += [f"    pub {t}  [{', '.join(types)}]" for t, types in sorted(pubs)]
                lines += [f"    sub {t}  [{', '.join(types)}]" for t, types in sorted(subs)]
    return Outcome(ACCEPTED, "\n".join(lines))


def _message_class(type_name: str) -> Any | None:
    pkg, kind, name = [*type_name.split("/"), "", ""][:3]
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError, ValueError):
        return None


def list_topics(*, wait: float = 1.5, window: float = 2.0) -> Outcome:
    """Every topic with its type, publishers, subscribers and rate measured over ``window`` s.

    The rate counts the intervals between arrivals (wall time) of a best-effort reader, so it
    is the rate the topic carries to a reader on this machine; "--" for fewer than two.
    """
    with _Session() as node:
        _discover(node, wait)
        topics = sorted(node.get_topic_names_and_types())
        if not topics or not [n for _, n in _others(node) if not is_console(n)]:
            return _no_nodes(wait)
        arrivals: dict[str, list[float]] = {}
        for name, types in topics:
            cls = _message_class(types[0]) if types else None
            if cls is None:
                continue
            arrivals[name] = []
            node.create_subscription(
                cls, name, lambda _m, got=arrivals[name]: got.append(time.monotonic()),
                COUNTING, raw=True,
            )  # fmt: skip
        _spin_for(node, window)
        rows = []
        for name, types in topics:
            stamps = arrivals.get(name)
            rate = None if stamps is None else message_rate(stamps)
            pubs = node.count_publishers(name)
            subs = node.count_subscribers(name) - (1 if stamps is not None else 0)
            shown = "--" if rate is None or not math.isfinite(rate) else f"{rate:.1f} Hz"
            rows.append((name, ", ".join(types), str(pubs), str(subs), shown))
    head = ("topic", "type", "pub", "sub", "rate")
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(4)]
    lines = [
        "  ".join(cell.ljust(widths[i]) if i < 4 else cell for i, cell in enumerate(row))
        for row in [head, *rows]
    ]
    lines.append(f"(rates over {window:g} s of wall time, ROS_DOMAIN_ID={domain_id()})")
    return Outcome(ACCEPTED, "\n".join(lines))
