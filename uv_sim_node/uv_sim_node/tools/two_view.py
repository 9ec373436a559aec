"""``two_view``: the report's ALVIN display of a run (ch. 7, Figs. 7.8-7.19) as PNG frames and an
animated GIF (and an MP4 where ``ffmpeg`` exists).

    two_view RUN --scenario NAME|FILE [--out DIR] [--every S | --stride N] [--fps F]
                 [--max-frames N] [--no-png] [--no-gif] [--mp4]

The upper view follows the vehicle over 200 ft (61 m) of the bottom, the lower one is a fixed
camera on 4000 ft (1219 m); both show the hull to scale at its pitch and the sonar beams from
their mounts to the echo (or to max range). RUN is a batch CSV or a bag directory; the scenario
(or ``--vehicle`` and ``--terrain``) gives the hull, the sonars and the bottom. Frames are taken
every ``--every`` s of sim time (default 1 s; ``--stride N``: every N-th recorded state instead),
at most ``--max-frames`` (the interval grows to fit). A progress line goes to stderr; the
written files are printed at the end, one per line. Exit codes: 0, 2 for a bad argument or file.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib as mpl

mpl.use("Agg")  # files only, never a window

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon
from matplotlib.text import Text
from PIL import Image

from uv_sim_node.core.errors import MISSING, ConfigError, UvError
from uv_sim_node.core.run_data import RunData, load_run
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.two_view import (
    CLOSE_WIDTH,
    FAR_WIDTH,
    Frame,
    Window,
    clip_polyline,
    far_window,
    frame_times,
    make_frame,
    vehicle_dimensions,
)
from uv_sim_node.core.types import FloatArray
from uv_sim_node.core.vehicle import VehicleParams
from uv_sim_node.tools.plot import context_for, default_out

DPI = 100
SIZE = (8.0, 7.0)  # inches: 800 x 700 px


@dataclass(frozen=True)
class FramePlan:
    """When frames are taken and which state row each one shows."""

    times: FloatArray
    rows: tuple[int, ...] | None  # --stride: the state rows themselves; None: interpolate


def plan_frames(
    run: RunData, *, every: float | None, stride: int | None, max_frames: int
) -> FramePlan:
    """The frame instants: every ``every`` s, or every ``stride``-th state row, thinned evenly to
    at most ``max_frames``.

    Raises:
        ConfigError: a non-positive ``every``, ``stride`` or ``max_frames``.
    """
    if max_frames < 1:
        raise ConfigError("--max-frames", "must be >= 1", max_frames)
    if stride is not None:
        if stride < 1:
            raise ConfigError("--stride", "must be >= 1", stride)
        rows = list(range(0, len(run.t), stride))
        if len(rows) > max_frames:
            rows = rows[:: math.ceil(len(rows) / max_frames)]
        return FramePlan(times=run.t[rows], rows=tuple(rows))
    step = 1.0 if every is None else every
    if not (math.isfinite(step) and step > 0.0):
        raise ConfigError("--every", "must be > 0 s", every)
    t0, t1 = float(run.t[0]), float(run.t[-1])
    step = max(step, (t1 - t0) / max(max_frames - 1, 1))
    return FramePlan(times=frame_times(t0, t1, step), rows=None)


def sonar_angles_at(run: RunData, vehicle: VehicleParams, t: float) -> list[float | None]:
    """rad per vehicle sonar: the angle of its last recorded ping at or before ``t`` (None when
    the run does not carry one; the beam is then drawn at the sonar's own pitch)."""
    out: list[float | None] = []
    for spec in vehicle.sonars:
        series = run.sonars.get(spec.name)
        if series is None or len(series) == 0:
            out.append(None)
            continue
        i = int(np.searchsorted(series.t, t, side="right")) - 1
        angle = float(series.column("angle")[max(i, 0)])
        out.append(angle if math.isfinite(angle) else None)
    return out


class Renderer:
    """One figure, reused for every frame: only the moving artists change (fast: ~30 ms)."""

    def __init__(
        self,
        run: RunData,
        vehicle: VehicleParams,
        terrain: ProfileTerrain | None,
        far: Window,
        name: str = "",
    ) -> None:
        self.fig = Figure(figsize=SIZE, dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        top, bottom = self.fig.subplots(2, 1, height_ratios=(1.15, 1.0))
        self.fig.subplots_adjust(left=0.09, right=0.98, top=0.90, bottom=0.07, hspace=0.32)
        self.close_ax: Axes = top
        self.far_ax: Axes = bottom
        self.title: Text = self.fig.suptitle("")
        name = name or Path(run.source).stem
        length, _ = vehicle_dimensions(vehicle)
        top.set_title(f"close-up: {CLOSE_WIDTH:.0f} m (200 ft) following {vehicle.name} "
                      f"({length:.1f} m)", fontsize="medium")  # fmt: skip
        bottom.set_title(f"far view: {far.width:.0f} m ({far.width / 0.3048:.0f} ft), fixed; "
                         f"{name}", fontsize="medium")  # fmt: skip
        for ax in (top, bottom):
            ax.set_facecolor("#dbe9f6")
            ax.set_xlabel("x north (m)")
            ax.set_ylabel("depth (m)")
        bottom.set_xlim(far.x0, far.x1)
        bottom.set_ylim(far.z1, far.z0)  # depth grows downwards
        if terrain is not None:
            for piece in clip_polyline(terrain.points, far):
                bottom.fill_between(piece[:, 0], piece[:, 1], far.z1, color="tan")
                bottom.plot(piece[:, 0], piece[:, 1], color="saddlebrown", lw=1.2)
        for ax in (top, bottom):
            ax.axhline(0.0, color="steelblue", lw=1.5)  # the sea surface, when in view
        top.set_aspect("equal", adjustable="box")
        (self.track,) = bottom.plot([], [], color="navy", lw=0.8, alpha=0.7)
        (self.far_marker,) = bottom.plot([], [], "o", color="orange", mec="k", ms=5)
        self.ground = Polygon(np.zeros((3, 2)), closed=True, fc="tan", ec="none")
        top.add_patch(self.ground)
        (self.bottom_line,) = top.plot([], [], color="saddlebrown", lw=2.0)
        self.hull = Polygon(np.zeros((3, 2)), closed=True, fc="orange", ec="k", lw=1.2, zorder=5)
        top.add_patch(self.hull)
        colors = ("tab:green", "tab:red", "tab:purple", "tab:cyan")
        self.beams: list[Line2D] = []
        self.far_beams: list[Line2D] = []
        for i, spec in enumerate(vehicle.sonars):
            color = colors[i % len(colors)]
            (line,) = top.plot([], [], color=color, lw=1.2, label=f"sonar {spec.name}", zorder=4)
            self.beams.append(line)
            (far_line,) = bottom.plot([], [], color=color, lw=0.8)
            self.far_beams.append(far_line)
        (self.echoes,) = top.plot([], [], "o", color="red", ms=4, zorder=6)
        if vehicle.sonars:
            top.legend(loc="upper right", fontsize="small")

    def draw(self, frame: Frame, track: FloatArray) -> Image.Image:
        """Render one frame to an RGB image."""
        c = frame.close
        self.close_ax.set_xlim(c.x0, c.x1)
        self.close_ax.set_ylim(c.z1, c.z0)
        xs: list[float] = []
        zs: list[float] = []
        ground: list[tuple[float, float]] = []
        for piece in frame.close_terrain:
            xs += [*piece[:, 0].tolist(), math.nan]
            zs += [*piece[:, 1].tolist(), math.nan]
            ground += [(float(x), float(z)) for x, z in piece]
        self.bottom_line.set_data(xs, zs)
        if len(ground) >= 2:
            poly = [*ground, (ground[-1][0], c.z1), (ground[0][0], c.z1)]
            self.ground.set_xy(np.array(poly))
            self.ground.set_visible(True)
        else:
            self.ground.set_visible(False)
        self.hull.set_xy(frame.outline)
        hits_x, hits_z = [], []
        for line, far_line, beam in zip(self.beams, self.far_beams, frame.beams, strict=True):
            data = ([beam.start[0], beam.end[0]], [beam.start[1], beam.end[1]])
            line.set_data(*data)
            far_line.set_data(*data)
            if beam.hit:
                hits_x.append(beam.end[0])
                hits_z.append(beam.end[1])
        self.echoes.set_data(hits_x, hits_z)
        self.track.set_data(track[:, 0], track[:, 1])
        centre = frame.outline[:-1].mean(axis=0)
        self.far_marker.set_data([centre[0]], [centre[1]])
        ranges = ", ".join(
            f"{b.name} {b.range:.1f} m" if b.hit else f"{b.name} no echo" for b in frame.beams
        )
        self.title.set_text(
            f"t = {frame.t:7.1f} s   x = {centre[0]:.1f} m   depth = {centre[1]:.1f} m"
            + (f"   sonars: {ranges}" if ranges else "")
        )
        self.canvas.draw()  # type: ignore[no-untyped-call]
        rgba = np.asarray(self.canvas.buffer_rgba())  # type: ignore[no-untyped-call]
        return Image.fromarray(rgba[:, :, :3].copy())


def render(
    run: RunData,
    vehicle: VehicleParams,
    terrain: ProfileTerrain | None,
    out_dir: Path,
    plan: FramePlan,
    *,
    png: bool = True,
    gif: bool = True,
    mp4: bool = False,
    fps: float = 10.0,
    progress: bool = True,
    name: str = "",
) -> list[Path]:
    """Draw the frames and write them (``frame_0000.png`` ...), ``two_view.gif`` and, when asked
    and ``ffmpeg`` exists, ``two_view.mp4``. ``name`` (default: the run's file name) is shown
    in the far view's title.

    Returns:
        The written files: the PNG frames in order, then the animations.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    far = far_window(terrain, run.states[:, 0], run.states[:, 2], FAR_WIDTH)
    renderer = Renderer(run, vehicle, terrain, far, name)
    dims = vehicle_dimensions(vehicle)
    images: list[Image.Image] = []
    written: list[Path] = []
    total = len(plan.times)
    for k, t in enumerate(plan.times):
        row = plan.rows[k] if plan.rows is not None else None
        state = run.states[row] if row is not None else run.state_at(float(t))
        frame = make_frame(
            float(t),
            state,
            vehicle,
            terrain,
            far,
            angles=sonar_angles_at(run, vehicle, float(t)),
            dimensions=dims,
        )
        upto = int(np.searchsorted(run.t, t, side="right"))
        track = np.vstack([run.states[:upto, [0, 2]], state[[0, 2]]])
        image = renderer.draw(frame, track)
        if png:
            path = out_dir / f"frame_{k:04d}.png"
            image.save(path)
            written.append(path)
        if gif or mp4:
            images.append(image)
        if progress and ((k + 1) % max(1, total // 50) == 0 or k + 1 == total):
            print(f"\rtwo_view: frame {k + 1}/{total} (t = {t:.1f} s)", end="", file=sys.stderr)
    if progress:
        print(file=sys.stderr)
    duration_ms = max(20, round(1000.0 / fps))
    if gif and images:
        path = out_dir / "two_view.gif"
        palette = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for im in images]
        palette[0].save(
            path, save_all=True, append_images=palette[1:], duration=duration_ms, loop=0
        )
        written.append(path)
    if mp4 and images:
        mp4_path = _write_mp4(images, out_dir / "two_view.mp4", fps)
        if mp4_path is not None:
            written.append(mp4_path)
    return written


def _write_mp4(images: Sequence[Image.Image], path: Path, fps: float) -> Path | None:
    """Pipe raw RGB frames into ffmpeg (H.264); None (with a note) when there is no ffmpeg."""
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        print("two_view: no ffmpeg on PATH: MP4 skipped (the GIF has the animation)",
              file=sys.stderr)  # fmt: skip
        return None
    w, h = images[0].size
    w2, h2 = w - w % 2, h - h % 2  # yuv420p needs even sizes
    cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-vf", f"crop={w2}:{h2}:0:0",
           "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(path)]  # fmt: skip
    proc = subprocess.run(  # a fixed argument list, no shell
        cmd, input=b"".join(im.tobytes() for im in images), check=False
    )
    if proc.returncode != 0:
        print(f"two_view: ffmpeg failed (code {proc.returncode}): MP4 skipped", file=sys.stderr)
        return None
    return path


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="two_view", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path, help="a batch CSV or a bag directory")
    parser.add_argument("--scenario", help="the run's scenario (vehicle and terrain)")
    parser.add_argument("--vehicle", help="the vehicle (a shipped name or a file)")
    parser.add_argument("--terrain", help="the bottom (a shipped name or a file)")
    parser.add_argument("--out", type=Path, help="output directory (default: RUN + _two_view)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--every", type=float, help="s of sim time between frames (default 1)")
    group.add_argument("--stride", type=int, help="every N-th recorded state instead")
    parser.add_argument("--fps", type=float, default=10.0, help="animation frames per second")
    parser.add_argument("--max-frames", type=int, default=300, help="at most this many frames")
    parser.add_argument("--no-png", action="store_true", help="write the animation only")
    parser.add_argument("--no-gif", action="store_true", help="write the PNG frames only")
    parser.add_argument("--mp4", action="store_true", help="also an MP4 (needs ffmpeg)")
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    return parser


def run(argv: Sequence[str]) -> int:
    """The command; returns the exit code."""
    args = _parser().parse_args(argv)
    if not (math.isfinite(args.fps) and args.fps > 0.0):
        raise ConfigError("--fps", "must be > 0", args.fps)
    ctx = context_for(args.scenario, args.terrain, args.vehicle)
    if ctx.vehicle is None:
        raise ConfigError(
            "--scenario", "needed (or --vehicle) to draw the hull and sonars", MISSING
        )
    data = load_run(args.run)
    plan = plan_frames(data, every=args.every, stride=args.stride, max_frames=args.max_frames)
    out = args.out or default_out(args.run, "_two_view")
    try:
        written = render(
            data,
            ctx.vehicle,
            ctx.terrain,
            out,
            plan,
            png=not args.no_png,
            gif=not args.no_gif,
            mp4=args.mp4,
            fps=args.fps,
            progress=not args.quiet,
            name=ctx.title,
        )
    except OSError as exc:
        raise ConfigError("--out", f"cannot write: {exc.strerror}", str(out)) from None
    print(f"two_view: {len(plan.times)} frames of {args.run} in {out}", file=sys.stderr)
    for path in written:
        print(path)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point: errors become one line and exit code 2, never a traceback."""
    try:
        return run(sys.argv[1:] if argv is None else argv)
    except UvError as exc:
        print(f"two_view: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
