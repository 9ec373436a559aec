"""``plot``: the report's figures of a run as PNG files, from a batch CSV or a bag.

    plot RUN [--scenario NAME|FILE] [--terrain NAME|FILE] [--vehicle NAME|FILE] [--out DIR]

RUN is a batch CSV (``scripts/batch.sh NAME --csv OUT``) or a bag directory recorded by the
graph (``scripts/run.sh NAME --bag DIR``). The scenario (or ``--terrain`` / ``--vehicle``)
gives the bottom for the profile and the clearance and the thrusters' limits; without it those
parts are left out. Files (those the run has data for):

    attitude.png    roll, pitch, yaw and their set points against time (report Fig. 4.6)
    position.png    x, y, depth and their set points against time (Fig. 5.3)
    track.png       plan (east, north) and profile (north, depth) with the bottom
    velocity.png    body velocities u, v, w and rates p, q, r
    clearance.png   distance to the bottom: nearest, straight below, sonar ranges
    thrusters.png   thrust per thruster (N and % of its limit), commanded and actual
    effort.png      effort per thruster over time: the running integral of |thrust| (N s) and
                    of thrust^2 (N^2 s), reversals and time saturated in the legend
    demand.png      the body wrench demanded of the thrusters
    modes.png       the supervisor's mode timeline with the fallback reasons

The written files are printed at the end, one per line. Exit codes: 0, 2 for a bad argument or
file (one line naming it).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")  # files only, never a window

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from uv_sim_node.core.effort import cumulative_abs, thruster_effort
from uv_sim_node.core.errors import ConfigError, UvError
from uv_sim_node.core.run_data import RunData, Series, load_run
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.terrain import ProfileTerrain, load_terrain
from uv_sim_node.core.two_view import Window, clip_polyline
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle

DPI = 100
FIG_SIZE = (10.0, 7.5)  # inches: 1000 x 750 px at DPI
SAMPLE_LIMIT = 20000
"""Rows drawn per curve at most (a long 100 Hz run is thinned evenly; the picture is the same)."""


@dataclass(frozen=True)
class Context:
    """What the figures may draw besides the run: the bottom, the vehicle, the control mode."""

    terrain: ProfileTerrain | None = None
    vehicle: VehicleParams | None = None
    control_mode: str = ""
    title: str = ""


def context_for(
    scenario: str | None, terrain: str | None = None, vehicle: str | None = None
) -> Context:
    """The context from a scenario, with ``terrain`` / ``vehicle`` overriding its files.

    Raises:
        ConfigError: a bad scenario, terrain or vehicle file.
    """
    terrain_name, vehicle_name, mode, title = terrain, vehicle, "", ""
    if scenario:
        sc = load_scenario(scenario)
        terrain_name = terrain_name or sc.terrain or None
        vehicle_name = vehicle_name or sc.vehicle
        mode = sc.control_mode or "open_loop"
        title = sc.name
    return Context(
        terrain=load_terrain(terrain_name) if terrain_name else None,
        vehicle=load_vehicle(vehicle_name) if vehicle_name else None,
        control_mode=mode,
        title=title,
    )


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _thin(n: int) -> slice:
    return slice(None, None, max(1, math.ceil(n / SAMPLE_LIMIT)))


def _figure(rows: int, cols: int = 1, sharex: bool = True) -> tuple[Figure, list[Axes]]:
    fig = Figure(figsize=FIG_SIZE, dpi=DPI, layout="constrained")
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, [a for row in axes for a in row]


def _steps(ax: Axes, series: Series, column: int, scale: float, label: str) -> None:
    values = series.values[:, column]
    if np.all(np.isnan(values)):
        return
    k = _thin(len(series))
    ax.step(series.t[k], scale * values[k], where="post", ls="--", color="k", lw=1.0, label=label)


def _title(fig: Figure, run: RunData, ctx: Context, what: str) -> None:
    name = ctx.title or Path(run.source).stem
    fig.suptitle(f"{name}: {what}")


def attitude_figure(run: RunData, ctx: Context) -> Figure:
    """Roll, pitch and yaw (deg) against time with the orientation set points (Fig. 4.6)."""
    fig, axes = _figure(3)
    k = _thin(len(run.t))
    sp = run.setpoints.get("orientation")
    for i, (ax, name) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
        ax.plot(run.t[k], np.degrees(run.states[k, 3 + i]), lw=1.5, label=name)
        if sp is not None:
            _steps(ax, sp, i, math.degrees(1.0), "set point")
        ax.set_ylabel(f"{name} (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("t (s)")
    _title(fig, run, ctx, "attitude")
    return fig


def position_figure(run: RunData, ctx: Context) -> Figure:
    """x, y and depth (m) against time with the position set points (Fig. 5.3)."""
    fig, axes = _figure(3)
    k = _thin(len(run.t))
    sp = run.setpoints.get("position")
    for i, (ax, name) in enumerate(zip(axes, ("x north", "y east", "depth z"), strict=True)):
        ax.plot(run.t[k], run.states[k, i], lw=1.5, label=name)
        if sp is not None:
            _steps(ax, sp, i, 1.0, "set point")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[2].invert_yaxis()
    axes[-1].set_xlabel("t (s)")
    _title(fig, run, ctx, "position")
    return fig


def track_figure(run: RunData, ctx: Context) -> Figure:
    """Plan view (east across, north up) and profile (north across, depth down) with the bottom."""
    fig, axes = _figure(2, 1, sharex=False)
    plan, profile = axes
    k = _thin(len(run.t))
    x, y, z = run.states[k, 0], run.states[k, 1], run.states[k, 2]
    plan.plot(y, x, lw=1.5, label="track")
    plan.plot(y[:1], x[:1], "go", label="start")
    plan.plot(y[-1:], x[-1:], "rs", label="end")
    plan.set_xlabel("y east (m)")
    plan.set_ylabel("x north (m)")
    plan.set_aspect("equal", adjustable="datalim")
    profile.plot(x, z, lw=1.5, label="track")
    profile.plot(x[:1], z[:1], "go")
    profile.plot(x[-1:], z[-1:], "rs")
    sp = run.setpoints.get("position")
    if sp is not None:
        # One marker per set point in force (a CSV repeats it on every row).
        same = np.all(np.isclose(sp.values[1:], sp.values[:-1], equal_nan=True), axis=1)
        held = sp.values[np.r_[True, ~same]]
        plan.plot(held[:, 1], held[:, 0], "kx", ms=8, label="set point")
        profile.plot(held[:, 0], held[:, 2], "kx", ms=8, label="set point")
    if ctx.terrain is not None:
        span = max(float(np.ptp(x)), 20.0)
        window = Window(float(np.min(x)) - span, float(np.max(x)) + span, -1e9, 1e9)
        for piece in clip_polyline(ctx.terrain.points, window):
            floor = float(np.max(piece[:, 1])) + 5.0
            profile.fill_between(piece[:, 0], piece[:, 1], floor, color="tan", alpha=0.6)
            profile.plot(piece[:, 0], piece[:, 1], color="saddlebrown", lw=1.5, label="bottom")
    profile.set_xlabel("x north (m)")
    profile.set_ylabel("depth z (m)")
    profile.invert_yaxis()
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "plan and profile")
    return fig


def velocity_figure(run: RunData, ctx: Context) -> Figure:
    """Body velocities (m/s) and rates (deg/s) against time."""
    fig, axes = _figure(2)
    k = _thin(len(run.t))
    for i, name in enumerate("uvw"):
        axes[0].plot(run.t[k], run.states[k, 6 + i], label=name)
    for i, name in enumerate("pqr"):
        axes[1].plot(run.t[k], np.degrees(run.states[k, 9 + i]), label=name)
    axes[0].set_ylabel("body velocity (m/s)")
    axes[1].set_ylabel("body rate (deg/s)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "velocities")
    return fig


def nearest_clearance(terrain: ProfileTerrain, states: FloatArray) -> FloatArray:
    """m, the signed shortest distance from the body origin to the bottom, per state row."""
    return np.array([terrain.clearance(row[:3]) for row in states], dtype=np.float64)


def clearance_figure(run: RunData, ctx: Context) -> Figure | None:
    """Distance to the bottom against time: nearest (from the terrain), straight below (the
    altitude), the controller's clearance and the sonar ranges; None without any of them."""
    fig, axes = _figure(1)
    ax = axes[0]
    drawn = False
    step = max(1, math.ceil(len(run.t) / 4000))  # terrain.clearance costs ~20 us per row
    if ctx.terrain is not None:
        rows = slice(None, None, step)
        ax.plot(run.t[rows], nearest_clearance(ctx.terrain, run.states[rows]), lw=1.5,
                label="nearest bottom (terrain)")  # fmt: skip
        drawn = True
    for series, label in ((run.altitude, "straight below"), (run.clearance, "controller")):
        if series is not None and np.any(np.isfinite(series.values[:, 0])):
            kk = _thin(len(series))
            ax.plot(series.t[kk], series.values[kk, 0], lw=1.0, label=label)
            drawn = True
    for name, sonar in run.sonars.items():
        valid = sonar.column("valid") > 0.5
        if np.any(valid):
            kk = _thin(int(np.count_nonzero(valid)))
            ax.plot(sonar.t[valid][kk], sonar.column("range")[valid][kk], ".", ms=3,
                    label=f"sonar {name}")  # fmt: skip
            drawn = True
    sp = run.setpoints.get("bottom_follow")
    if sp is not None:
        _steps(ax, sp, 0, 1.0, "distance set point")
    if not drawn:
        return None
    ax.axhline(0.0, color="saddlebrown", lw=1.0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance to the bottom (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "clearance")
    return fig


def thrusters_figure(run: RunData, ctx: Context) -> Figure | None:
    """Thrust per thruster (N; and % of its forward/reverse limit with the vehicle), actual
    solid and commanded dashed; None without thrust data."""
    actual = run.thrust or run.thrust_command
    if actual is None:
        return None
    limits: dict[str, tuple[float, float]] = {}
    if ctx.vehicle is not None:
        limits = {t.name: (t.max_forward, t.max_reverse) for t in ctx.vehicle.thrusters}
    percent = bool(limits) and all(n in limits for n in actual.names)
    fig, axes = _figure(2 if percent else 1)
    colors = [f"C{i % 10}" for i in range(len(actual.names))]
    for series, style in ((run.thrust, "-"), (run.thrust_command, "--")):
        if series is None:
            continue
        k = _thin(len(series))
        for i, name in enumerate(series.names):
            v = series.values[k, i]
            color = colors[actual.names.index(name)] if name in actual.names else None
            label = name if style == "-" or run.thrust is None else None
            # A command holds until the next one; the actual thrust is sampled.
            draw = "steps-post" if style == "--" else "default"
            axes[0].plot(series.t[k], v, style, color=color, lw=1.2, label=label, drawstyle=draw)
            if percent and name in limits:
                fwd, rev = limits[name]
                scaled = np.where(v >= 0.0, v / fwd, v / max(rev, 1e-12)) * 100.0
                axes[1].plot(series.t[k], scaled, style, color=color, lw=1.2, drawstyle=draw)
    axes[0].set_ylabel("thrust (N)")
    if percent:
        axes[1].set_ylabel("thrust (% of limit)")
        axes[1].set_ylim(-110.0, 110.0)
    axes[-1].set_xlabel("t (s)" + ("; dashed: commanded" if run.thrust_command else ""))
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "thrusters")
    return fig


def effort_figure(run: RunData, ctx: Context) -> Figure | None:
    """Effort over time per thruster (``core.effort``): the running integrals of |thrust| and
    of thrust^2, and in the legend the reversals per minute and the time saturated (with the
    vehicle, for the limits); None without actual thrust or with fewer than two samples."""
    series = run.thrust
    if series is None:
        return None
    # A bag repeats a sample's stamp while the world is held at t = 0, and a row may lack a
    # thruster (NaN): integrate over the finite samples of increasing time only.
    t, values = series.t, series.values
    keep = np.all(np.isfinite(values), axis=1) & np.isfinite(t)
    t, values = t[keep], values[keep]
    if len(t) < 2:
        return None
    later = np.concatenate([[True], t[1:] > np.maximum.accumulate(t)[:-1]])
    t, values = t[later], values[later]
    if len(t) < 2:
        return None
    fig, axes = _figure(2)
    cum = cumulative_abs(t, values)
    cum_sq = cumulative_abs(t, values**2)
    specs = {} if ctx.vehicle is None else {x.name: x for x in ctx.vehicle.thrusters}
    k = _thin(len(t))
    for i, name in enumerate(series.names):
        label = name
        if name in specs:
            (e,) = thruster_effort(t, values[:, [i]], [specs[name]])
            label = (
                f"{name}: {e.abs_integral:.3g} N s, {e.reversals_per_minute:.2f} rev/min, "
                f"sat {e.saturated_time:.0f} s"
            )
        axes[0].plot(t[k], cum[k, i], lw=1.2, label=label)
        axes[1].plot(t[k], cum_sq[k, i], lw=1.2)
    axes[0].set_ylabel("integral |thrust| (N s)")
    axes[1].set_ylabel("integral thrust^2 (N^2 s)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "effort")
    return fig


def demand_figure(run: RunData, ctx: Context) -> Figure | None:
    """The body wrench demanded of the thrusters: forces and moments; None without it."""
    if run.demand is None:
        return None
    fig, axes = _figure(2)
    k = _thin(len(run.demand))
    for i, name in enumerate(run.demand.names):
        ax = axes[0] if i < 3 else axes[1]
        ax.step(run.demand.t[k], run.demand.values[k, i], where="post", label=name)
    axes[0].set_ylabel("force (N)")
    axes[1].set_ylabel("moment (N m)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    _title(fig, run, ctx, "body demand")
    return fig


def mode_spans(run: RunData, ctx: Context) -> list[tuple[float, float, str]]:
    """The supervisor's spans; for a run without a supervisor, the scenario's one mode."""
    spans = run.mode_spans()
    if not spans and ctx.control_mode:
        spans = [(float(run.t[0]), run.end_time, ctx.control_mode)]
    return spans


def modes_figure(run: RunData, ctx: Context) -> Figure | None:
    """Which mode was in force when, one bar row per mode, the fallback reasons written at the
    changes; None without a mode."""
    spans = mode_spans(run, ctx)
    if not spans:
        return None
    names: list[str] = []
    for _, _, mode in spans:
        if mode not in names:
            names.append(mode)
    fig = Figure(figsize=(FIG_SIZE[0], 1.2 + 0.6 * len(names)), dpi=DPI, layout="constrained")
    ax = fig.subplots()
    for t0, t1, mode in spans:
        row = names.index(mode)
        ax.broken_barh([(t0, max(t1 - t0, 1e-9))], (row - 0.4, 0.8), color=f"C{row % 10}")
    for change in run.modes:
        if change.reason:
            row = names.index(change.mode)
            ax.annotate(change.reason, (change.t, row + 0.45), fontsize="small", color="darkred")
            ax.axvline(change.t, color="darkred", lw=0.8, ls=":")
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_xlim(float(run.t[0]), max(run.end_time, float(run.t[0]) + 1e-6))
    ax.set_xlabel("t (s)")
    ax.grid(True, axis="x", alpha=0.3)
    _title(fig, run, ctx, "modes")
    return fig


FIGURES: tuple[tuple[str, Callable[[RunData, Context], Figure | None]], ...] = (
    ("attitude", attitude_figure),
    ("position", position_figure),
    ("track", track_figure),
    ("velocity", velocity_figure),
    ("clearance", clearance_figure),
    ("thrusters", thrusters_figure),
    ("effort", effort_figure),
    ("demand", demand_figure),
    ("modes", modes_figure),
)
"""File stem and figure maker, in the order they are written."""


def make_plots(
    run: RunData, out_dir: Path, ctx: Context, only: Sequence[str] | None = None
) -> list[Path]:
    """Write the figures the run has data for as ``<out_dir>/<name>.png``.

    Args:
        run: the run.
        out_dir: created if missing.
        ctx: bottom, vehicle and mode for the figures that use them.
        only: figure names to make (default: all).

    Returns:
        The written files, in :data:`FIGURES` order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, maker in FIGURES:
        if only is not None and name not in only:
            continue
        fig = maker(run, ctx)
        if fig is None:
            continue
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=DPI)
        written.append(path)
    return written


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="plot", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a batch CSV or a bag directory")
    parser.add_argument("--scenario", help="the run's scenario (terrain, vehicle, mode)")
    parser.add_argument("--terrain", help="the bottom (a shipped name or a file)")
    parser.add_argument("--vehicle", help="the vehicle (a shipped name or a file)")
    parser.add_argument("--out", type=Path, help="output directory (default: RUN's stem + _plots)")
    parser.add_argument(
        "--only", help="comma-separated figure names: " + ",".join(n for n, _ in FIGURES)
    )
    return parser


def default_out(run_path: Path, suffix: str) -> Path:
    """``<run dir>/<run stem><suffix>``: next to a CSV, inside its parent for a bag."""
    return run_path.with_name(run_path.stem + suffix)


def run(argv: Sequence[str]) -> int:
    """The command; returns the exit code."""
    args = _parser().parse_args(argv)
    only = None
    if args.only:
        only = [s.strip() for s in args.only.split(",") if s.strip()]
        unknown = [s for s in only if s not in dict(FIGURES)]
        if unknown:
            raise ConfigError("--only", f"unknown figure; known: {', '.join(dict(FIGURES))}",
                              unknown[0])  # fmt: skip
    ctx = context_for(args.scenario, args.terrain, args.vehicle)
    data = load_run(args.run)
    out = args.out or default_out(args.run, "_plots")
    try:
        written = make_plots(data, out, ctx, only)
    except OSError as exc:
        raise ConfigError("--out", f"cannot write: {exc.strerror}", str(out)) from None
    print(f"plot: {len(written)} figures of {args.run} in {out}", file=sys.stderr)
    for path in written:
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: errors become one line and exit code 2, never a traceback."""
    try:
        return run(sys.argv[1:] if argv is None else argv)
    except UvError as exc:
        print(f"plot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
