"""``batch``: run a scenario in-process (no DDS), describe a vehicle, check a scenario.

    batch SCENARIO --csv OUT            simulate and write the trajectory
    batch --describe-vehicle NAME|FILE  print the resolved SI parameters as JSON
    batch --check SCENARIO              validate and print the scenario's summary as JSON

Errors in files or arguments print one line naming the field and value and exit with code 2;
a model failure (e.g. pitch reaching 90 deg) exits with code 3. ``--check`` reads the vehicle
and terrain files too, so it finds every file error a run would.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

from uv_sim_node.core.batch import BatchResult, run_open_loop, write_csv
from uv_sim_node.core.errors import MISSING, ConfigError, ModelError, UvError
from uv_sim_node.core.scenario import Scenario, load_scenario
from uv_sim_node.core.simulation import simulation_from_scenario
from uv_sim_node.core.vehicle import describe_vehicle, load_vehicle


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="batch", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("scenario", nargs="?", help="a shipped scenario name or a file")
    parser.add_argument("--csv", type=Path, help="write the trajectory here")
    parser.add_argument(
        "--describe-vehicle",
        metavar="NAME_OR_FILE",
        help="print a vehicle's resolved SI parameters as JSON",
    )
    parser.add_argument(
        "--check", action="store_true", help="validate the scenario and print its summary as JSON"
    )
    return parser


def _summary(scenario_name: str) -> dict[str, object]:
    sc = load_scenario(scenario_name)
    simulation_from_scenario(sc)  # reads and checks the vehicle and terrain files
    return {
        "name": sc.name,
        "source": sc.source,
        "vehicle": sc.vehicle,
        "terrain": sc.terrain,
        "duration": sc.duration,
        "dt": sc.dt,
        "realtime_factor": sc.graph.realtime_factor,
        "link": sc.link.mode.value,
        # A control section without a mode is orientation control: say so, so that nothing
        # runs it open loop.
        "control": sc.control_mode,
    }


Runner = Callable[[Scenario], BatchResult]


def open_loop_only(scenario: Scenario) -> BatchResult:
    """This package's runner: open loop; a ``control`` section belongs to uv_control_nodes.

    Raises:
        ConfigError: the scenario is closed-loop (running it open loop would be wrong).
    """
    if scenario.control:
        raise ConfigError(
            "control",
            "closed-loop scenario: run it with uv_control_nodes' batch (scripts/batch.sh does)",
            scenario.control.get("mode", MISSING),
            source=scenario.source,
        )
    return run_open_loop(scenario)


def run(argv: list[str], runner: Runner = open_loop_only) -> int:
    """The command; returns the exit code.

    Args:
        argv: the arguments.
        runner: runs a scenario (uv_control_nodes passes one that also runs closed loops).
    """
    args = _parser().parse_args(argv)
    if args.describe_vehicle:
        print(json.dumps(describe_vehicle(load_vehicle(args.describe_vehicle)), indent=2))
        return 0
    if not args.scenario:
        raise ConfigError("scenario", "is required (a shipped name or a file)", MISSING)
    if args.check:
        print(json.dumps(_summary(args.scenario), indent=2))
        return 0
    scenario = load_scenario(args.scenario)
    wall = time.perf_counter()
    result = runner(scenario)
    wall = time.perf_counter() - wall
    if args.csv:
        try:
            write_csv(result, args.csv)
        except OSError as exc:
            raise ConfigError("--csv", f"cannot write: {exc.strerror}", str(args.csv)) from None
    final = result.states[-1]
    print(
        f"batch: {scenario.name}: {scenario.steps} steps of {scenario.dt:g} s on "
        f"{scenario.vehicle} in {wall:.3f} s ({scenario.duration / wall:.0f}x real time)",
        file=sys.stderr,
    )
    print(
        f"batch: final position NED [{final[0]:.3f}, {final[1]:.3f}, {final[2]:.3f}] m, "
        f"velocity [{final[6]:.3f}, {final[7]:.3f}, {final[8]:.3f}] m/s"
        + (f"; wrote {args.csv}" if args.csv else ""),
        file=sys.stderr,
    )
    return 0


def main(argv: list[str] | None = None, runner: Runner = open_loop_only) -> int:
    """Entry point: errors become one line and an exit code, never a traceback."""
    try:
        return run(sys.argv[1:] if argv is None else argv, runner)
    except ConfigError as exc:
        print(f"batch: error: {exc}", file=sys.stderr)
        return 2
    except ModelError as exc:
        print(f"batch: model error: {exc}", file=sys.stderr)
        return 3
    except UvError as exc:  # e.g. an allocation the vehicle's thrusters cannot make
        print(f"batch: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # e.g. piped into `head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
