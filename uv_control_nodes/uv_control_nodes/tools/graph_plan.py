"""``python -m uv_control_nodes.tools.graph_plan SCENARIO [options]``: the graph run.sh starts.

Prints, tab-separated, one summary line (``name source mode pacing realtime_factor duration
out bag``: the run's directory and its bag, "-" for none) and then one line per process in
start order (``package executable ARGS...``, the arguments after ``--ros-args`` included).
run.sh reads it; a person can read it to see what a run starts. The run's directory is
``--out``, else ``RUNS/<name>-<time>``; with ``--record`` the bag is ``OUT/bag``; the
simulator's progress file is ``OUT/logs/progress``. Exit codes: 0, 2 for a bad scenario or
option (one line naming it).
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path
from typing import NoReturn

from uv_control_nodes.core.graph_plan import plan_graph
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import load_scenario


def _number(text: str) -> float:
    """A number as given (``-1`` stays ``-1`` in a message)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None
    return int(value) if value.is_integer() and "." not in text else value


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="graph_plan", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="a shipped scenario name or a scenario file")
    parser.add_argument("--pacing", help="realtime or sync (default: the scenario's)")
    parser.add_argument(
        "--realtime-factor", type=_number, help="sim s per wall s (sync: 0 = no ceiling)"
    )
    parser.add_argument("--duration", type=_number, help="s of sim time")
    parser.add_argument("--bag", default="", help="record every topic into this bag")
    parser.add_argument("--record", action="store_true", help="record into OUT/bag")
    parser.add_argument("--out", default="", help="the run's directory")
    parser.add_argument("--runs", default="runs", help="where runs go without --out")
    parser.add_argument(
        "--view-port", type=int, default=None, help="start foxglove_view on this port"
    )
    return parser


def _check_free(port: int) -> None:
    """A taken view port stops the run before anything starts (the view would exit 2 alone)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError as exc:
            raise ConfigError(
                "--view-port", f"cannot serve on 127.0.0.1: {exc.strerror}", port
            ) from None
        # Closed at once: the port is free again for foxglove_view (SO_REUSEADDR is not needed
        # for a socket that never listened).


def main(argv: list[str] | None = None) -> int:
    """Print the plan; 2 for a bad scenario or option."""
    args = _parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        stamp = time.strftime("%Y%m%d-%H%M%S")
        out = Path(args.out or Path(args.runs) / f"{scenario.name}-{stamp}").absolute()
        bag = args.bag or (str(out / "bag") if args.record else "")
        plan = plan_graph(
            scenario,
            pacing=args.pacing,
            realtime_factor=args.realtime_factor,
            duration=args.duration,
            bag=bag,
            progress_path=str(out / "logs" / "progress"),
            view_port=args.view_port,
        )
        if args.view_port:
            _check_free(args.view_port)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    head = (plan.name, plan.source, plan.mode or "-", plan.pacing.value,
            repr(plan.realtime_factor), repr(plan.duration), str(out), bag or "-")  # fmt: skip
    print("\t".join(head))
    for node in plan.nodes:
        print("\t".join((node.package, node.executable, *node.ros_args())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
