"""``python -m uv_control_nodes.tools.two_hosts COMMAND``: the network of scripts/two_hosts.sh.

Commands (the logic is :mod:`uv_control_nodes.core.two_hosts`; this runs it):

* ``plan SCENARIO [--pacing ..] [--realtime-factor X] [--duration S] [--record|--bag DIR]
  [--out DIR] [--runs DIR] [impairments]``: checks everything and prints, tab-separated, the
  summary line of ``tools/graph_plan`` plus the impairments, then one line per process
  ``NETNS PACKAGE EXECUTABLE ARGS...``.
* ``up [impairments]``: makes the namespaces, the veths, the bridge and the impairments; says
  what falls back (netem where the kernel has none). On a failure it removes what it made.
* ``down``: removes the namespaces (and with them every interface, qdisc and rule).
* ``partition-watch --progress FILE --partition START:SECONDS``: cuts the tether when the
  simulator's progress file says sim time START and heals it SECONDS later; heals on SIGINT
  or SIGTERM too.

Every command takes ``--netns-prefix P`` (default ``uv``) and ``--subnet A.B.C``. Exit codes:
0; 1 a command of ``ip``/``tc``/``nft`` failed (its line and error printed); 2 a bad option.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import FrameType
from typing import NoReturn

from uv_control_nodes.core.graph_plan import plan_graph
from uv_control_nodes.core.two_hosts import (
    SIDES,
    Impairments,
    Network,
    Partition,
    fastdds_profile,
    launch_lines,
    parse_partition,
    partition_active,
    sim_time_of_progress,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import load_scenario

PREFIX = "[two_hosts] "


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number (got {text!r})") from None


def _parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="two_hosts", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    common = _OneLineParser(add_help=False)
    common.add_argument("--netns-prefix", default="uv", help="namespaces PREFIX-vehicle, ...")
    common.add_argument("--subnet", default="10.77.0", help="the /24's first three octets")
    bad = _OneLineParser(add_help=False)
    bad.add_argument("--loss", type=_number, help="% of UDP dropped each way")
    bad.add_argument("--rate", type=_number, help="kbit/s each way")
    bad.add_argument("--delay", type=_number, help="ms (netem, where the kernel has it)")
    bad.add_argument("--jitter", type=_number, help="ms (netem, with --delay)")
    bad.add_argument("--partition", default="", help="START:SECONDS of sim time")
    plan = sub.add_parser("plan", parents=[common, bad])
    plan.add_argument("scenario")
    plan.add_argument("--pacing")
    plan.add_argument("--realtime-factor", type=_number)
    plan.add_argument("--duration", type=_number)
    plan.add_argument("--bag", default="")
    plan.add_argument("--record", action="store_true")
    plan.add_argument("--out", default="")
    plan.add_argument("--runs", default="runs")
    up = sub.add_parser("up", parents=[common, bad])
    up.add_argument("--profiles", default="", help="write DIR/fastdds_<side>.xml")
    sub.add_parser("down", parents=[common])
    watch = sub.add_parser("partition-watch", parents=[common])
    watch.add_argument("--progress", required=True, help="the simulator's progress file")
    watch.add_argument("--partition", required=True, help="START:SECONDS of sim time")
    return parser


def _impairments(args: argparse.Namespace) -> Impairments:
    return Impairments(
        loss=args.loss,
        rate_kbit=args.rate,
        delay_ms=args.delay,
        jitter_ms=args.jitter,
        partition=parse_partition(args.partition) if args.partition else None,
    )


def _run(cmd: list[str], *, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run one command; on a failure (``check``) raise with its line and its error."""
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if check and done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: {(done.stderr or done.stdout).strip()}")
    return done


def _log(text: str) -> None:
    print(PREFIX + text, file=sys.stderr, flush=True)


def _plan(args: argparse.Namespace, network: Network) -> int:
    scenario = load_scenario(args.scenario)
    imp = _impairments(args)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = Path(args.out or Path(args.runs) / f"{scenario.name}-two_hosts-{stamp}").absolute()
    bag = args.bag or (str(out / "bag") if args.record else "")
    plan = plan_graph(
        scenario,
        pacing=args.pacing,
        realtime_factor=args.realtime_factor,
        duration=args.duration,
        bag=bag,
        progress_path=str(out / "logs" / "progress"),
    )
    if imp.partition and plan.duration and imp.partition.start >= plan.duration:
        raise ConfigError("--partition", f"starts after the run's end ({plan.duration:g} s)",
                          args.partition)  # fmt: skip
    head = (plan.name, plan.source, plan.mode or "-", plan.pacing.value,
            repr(plan.realtime_factor), repr(plan.duration), str(out), bag or "-",
            imp.describe())  # fmt: skip
    print("\t".join(head))
    for line in launch_lines(plan, network):
        print("\t".join(line))
    return 0


def _down(network: Network) -> int:
    for cmd in network.down():
        _run(cmd, check=False)
    left = _run(["ip", "netns", "list"], check=False).stdout.split()
    ours = [n for n in left if n.startswith(f"{network.prefix}-")]
    if ours:
        _log(f"error: namespaces left behind: {ours}")
        return 1
    return 0


def _up(args: argparse.Namespace, network: Network) -> int:
    imp = _impairments(args)
    if args.profiles:
        for side in SIDES:
            Path(args.profiles, f"fastdds_{side}.xml").write_text(fastdds_profile(network, side))
    try:
        for cmd in network.up():
            _run(cmd)
        netem = False
        if imp.wants_netem:
            probe = _run(network.netem_probe()[0], check=False)
            netem = probe.returncode == 0
            if netem:
                _run(network.netem_probe()[1])
            else:
                _log(
                    "this kernel has no netem (tc: "
                    f"{(probe.stderr or probe.stdout).strip()}): --delay/--jitter fall back to "
                    "none; propagation delay stays the link node's (an acoustic scenario's "
                    "range / c)"
                )
        for cmd in network.impair(imp, netem=netem):
            _run(cmd)
    except RuntimeError as exc:
        _log(f"error: {exc}")
        _down(network)
        return 1
    sides = ", ".join(f"{network.netns(s)} {network.address(s)}" for s in SIDES)
    _log(f"network up: {sides}; impairments: {imp.describe()}")
    return 0


def _watch(args: argparse.Namespace, network: Network) -> int:
    partition: Partition = parse_partition(args.partition)
    progress = Path(args.progress)
    state = {"cut": False, "stop": False}

    def heal() -> None:
        if state["cut"]:
            for cmd in network.partition(False):
                _run(cmd, check=False)
            state["cut"] = False

    def on_signal(_sig: int, _frame: FrameType | None) -> None:
        state["stop"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        while not state["stop"]:
            try:
                t = sim_time_of_progress(progress.read_text())
            except OSError:
                t = None
            if t is not None:
                want = partition_active(partition, t)
                if want and not state["cut"]:
                    for cmd in network.partition(True):
                        _run(cmd)
                    state["cut"] = True
                    _log(f"partition: tether cut at t={t:.2f} s (for {partition.seconds:g} s)")
                elif not want and state["cut"]:
                    heal()
                    _log(f"partition: tether healed at t={t:.2f} s")
                if t >= partition.end:
                    break
            time.sleep(0.05)
    except RuntimeError as exc:
        _log(f"error: {exc}")
        heal()
        return 1
    heal()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run one command; see the module's docstring for the exit codes."""
    args = _parser().parse_args(argv)
    try:
        network = Network(prefix=args.netns_prefix, subnet=args.subnet)
        if args.command == "plan":
            return _plan(args, network)
        if args.command == "down":
            return _down(network)
        if args.command == "up":
            return _up(args, network)
        return _watch(args, network)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
