"""``console``: the operator's console of a running graph (there is no ros2cli here).

    console status [--refresh HZ] [--stale-after S] [--vehicle NAME|FILE] [--once S]
    console mode NAME                         manual, orientation, position, bottom-follow, alvin
    console set orientation PHI THETA PSI     deg
    console set position X Y Z                m, NED (Z: depth)
    console set bottom-follow DISTANCE SPEED [DEPTH YAW]     m, m/s [, m, deg]
    console set alvin RANGE SPEED             m, m/s
    console nodes [-v]
    console topics [--window S]

The graph is the one on the environment's ROS_DOMAIN_ID. Exit codes: 0 accepted (or shown),
1 refused by the supervisor, 2 bad arguments, 3 the graph is not running (no supervisor
answers within ``--timeout``, no node there). docs/console.md has the whole story.
"""

from __future__ import annotations

import argparse
import math
import sys

from uv_control_nodes.core.console_model import (
    MODES,
    Request,
    RequestError,
    mode_request,
    setpoint_request,
)

BAD_ARGUMENTS = 2
SET_TARGETS = ("orientation", "position", "bottom-follow", "alvin")


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0 (got {text!r})")
    return value


def parser() -> argparse.ArgumentParser:
    """The command line (argparse exits 2 on bad arguments)."""
    top = argparse.ArgumentParser(
        prog="console",
        description="Operator's console of the uv-sim graph on $ROS_DOMAIN_ID.",
        epilog=(
            "exit codes: 0 accepted, 1 refused, 2 bad arguments, 3 graph not running, "
            "130 interrupted (Ctrl-C)"
        ),
    )
    verbs = top.add_subparsers(dest="verb", required=True, metavar="VERB")

    status = verbs.add_parser("status", help="live display of the graph (Ctrl-C quits)")
    status.add_argument("--refresh", type=_positive, default=4.0, help="Hz (default 4)")
    status.add_argument(
        "--stale-after", type=_positive, default=3.0,
        help="s of silence before a node stopped talking (default 3, at 1x)",
    )  # fmt: skip
    status.add_argument("--vehicle", help="vehicle name or file (default: found by thrusters)")
    status.add_argument(
        "--once", type=_positive, metavar="S",
        help="listen S seconds, print one frame and exit (no live screen)",
    )  # fmt: skip

    def requests(p: argparse.ArgumentParser) -> None:
        p.add_argument("--timeout", type=_positive, default=5.0, help="s (default 5)")
        p.add_argument("--requester", default="console", help="who asks (default console)")

    mode = verbs.add_parser("mode", help=f"ask the supervisor for a mode ({', '.join(MODES)})")
    mode.add_argument("name")
    requests(mode)
    setp = verbs.add_parser("set", help="send a set point through the supervisor")
    setp.add_argument("target", choices=SET_TARGETS)
    setp.add_argument("values", nargs="+", metavar="VALUE")
    requests(setp)

    nodes = verbs.add_parser("nodes", help="the graph's nodes")
    nodes.add_argument("-v", "--verbose", action="store_true", help="with their topics")
    nodes.add_argument("--wait", type=_positive, default=2.0, help="s of discovery (2)")
    topics = verbs.add_parser("topics", help="the graph's topics with message rates")
    topics.add_argument("--window", type=_positive, default=2.0, help="s of counting (2)")
    topics.add_argument("--wait", type=_positive, default=1.5, help="s of discovery (1.5)")
    return top


def _request(args: argparse.Namespace) -> Request:
    if args.verb == "mode":
        return mode_request(args.name)
    return setpoint_request(args.target, args.values)


def main(argv: list[str] | None = None) -> int:
    """Entry point: parse, run the verb, print its line, return its exit code."""
    args = parser().parse_args(argv)
    if args.verb == "status":
        # Imported here: the display pulls in numba (kinematics), rclpy; a bad request need not.
        from uv_control_nodes.nodes.console_node import run_status  # noqa: PLC0415

        try:
            return run_status(
                refresh=args.refresh,
                stale_after=args.stale_after,
                vehicle=args.vehicle,
                once=args.once,
            )
        except KeyboardInterrupt:
            return 0
    request: Request | None = None
    if args.verb in ("mode", "set"):
        try:
            request = _request(args)
        except RequestError as exc:
            print(f"console: error: {exc}", file=sys.stderr)
            return BAD_ARGUMENTS
    from uv_control_nodes.nodes import console_client  # noqa: PLC0415

    try:
        if request is not None:
            outcome = console_client.call(request, requester=args.requester, timeout=args.timeout)
        elif args.verb == "nodes":
            outcome = console_client.list_nodes(wait=args.wait, verbose=args.verbose)
        else:
            outcome = console_client.list_topics(wait=args.wait, window=args.window)
    except KeyboardInterrupt:
        return 130
    print(outcome.text, file=sys.stderr if outcome.error else sys.stdout)
    return outcome.code


if __name__ == "__main__":
    sys.exit(main())
