"""``batch``: run a scenario in-process (no DDS), describe a vehicle, check a scenario.

    batch SCENARIO --csv OUT            simulate and write the trajectory (and OUT's summary,
                                        OUT.summary.json: errors by mode, effort per thruster)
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
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from uv_sim_node.core.batch import BatchResult, run_open_loop, write_csv
from uv_sim_node.core.effort import thruster_effort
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


def run_summary(scenario: Scenario, result: BatchResult) -> dict[str, Any]:
    """The runner's summary, or (open loop) the scenario and the effort per thruster."""
    if result.summary:
        return dict(result.summary)
    thrusters = load_vehicle(scenario.vehicle).thrusters
    return {
        "scenario": scenario.name,
        "mode": "open_loop",
        "duration": float(result.t[-1]),
        "errors": {},
        "effort": [e.as_dict() for e in thruster_effort(result.t, result.thrust, thrusters)],
    }


def summary_lines(summary: Mapping[str, Any]) -> list[str]:
    """The summary as batch prints it: the errors on one line, then a line per thruster."""
    lines = []
    parts = []
    for name, value in summary.get("errors", {}).items():
        if isinstance(value, Mapping):
            unit = "deg" if summary.get("mode") == "orientation" else "m"
            parts.append(f"{name} final {value['final']:+.3g} rms {value['rms']:.3g} {unit}")
        else:
            parts.append(f"{name} {value:.3g}")
    if parts:
        lines.append("errors: " + "; ".join(parts))
    for e in summary.get("effort", []):
        lines.append(
            f"effort {e['name']}: {e['abs_integral']:.4g} N s (mean {e['mean_abs']:.3g} N), "
            f"{e['square_integral']:.4g} N^2 s, {e['reversals_per_minute']:.2f} reversals/min, "
            f"saturated {e['saturated_time']:.1f} s"
        )
    return lines


def summary_path(csv_path: Path) -> Path:
    """``OUT.csv`` -> ``OUT.summary.json`` (the run's summary beside its CSV)."""
    return csv_path.with_name(csv_path.stem + ".summary.json")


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
    summary = run_summary(scenario, result)
    if args.csv:
        try:
            write_csv(result, args.csv)
            summary_path(args.csv).write_text(json.dumps(summary, indent=2) + "\n")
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
    for line in summary_lines(summary):
        print(f"batch: {line}", file=sys.stderr)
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
