"""plot: the report's figures as PNG files from a batch CSV and from a bag, showing the run."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from numpy.testing import assert_array_equal
from PIL import Image
from scipy.integrate import cumulative_trapezoid

from tests.uv_sim_node.pictures_data import ALVIN_SCENARIO, alvin_csv, graph_bag
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.run_data import load_run
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.tools import plot


def _pixels(path: Path | io.BytesIO) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def assert_drawn(path: Path, size: tuple[int, int]) -> np.ndarray:
    """The PNG has the size and is not blank: many colours, a good share of non-white."""
    px = _pixels(path)
    assert (px.shape[1], px.shape[0]) == size
    wide = px.astype(np.int32)
    packed = (wide[..., 0] << 16) | (wide[..., 1] << 8) | wide[..., 2]
    assert len(np.unique(packed)) > 30  # colours (np.unique(axis=0) is 100x slower)
    non_white = np.mean(np.any(px < 245, axis=2))
    assert non_white > 0.03
    return px


def assert_curves_at(path: Path, fig: Figure, t: np.ndarray, values: np.ndarray) -> None:
    """The PNG is ``fig`` as drawn, and axes i shows (t, values[:, i]) as its first curve: at 25
    times across the run that curve's colour is within 2 px of where the axes put them."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=plot.DPI)
    buf.seek(0)
    px = _pixels(path)
    assert_array_equal(_pixels(buf), px)  # the same picture: fig's transforms place the file's
    height = px.shape[0]
    ks = np.linspace(0, len(t) - 1, 25).round().astype(int)
    for i, ax in enumerate(fig.axes):
        colour = 255.0 * np.array(to_rgb(ax.get_lines()[0].get_color()))
        legend = ax.get_legend().get_window_extent()
        for x, y in ax.transData.transform(np.column_stack([t[ks], values[ks, i]])):
            assert ax.bbox.contains(x, y), f"{ax.get_ylabel()}: ({x:.0f}, {y:.0f}) px off the axes"
            if legend.contains(x, y):
                continue
            col, row = round(x), round(height - y)
            window = px[row - 2 : row + 3, col - 2 : col + 3].reshape(-1, 3)
            # anti-aliased: the nearest pixel within 40 of the colour (measured 0 on every point)
            nearest = float(np.min(np.linalg.norm(window - colour, axis=1)))
            assert nearest < 40.0, f"{ax.get_ylabel()}: no curve at ({x:.0f}, {y:.0f}) px"


@pytest.fixture(scope="module")
def csv_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ALVIN open-loop scenario run in batch: a real CSV."""
    return alvin_csv(tmp_path_factory.mktemp("alvin") / "alvin.csv")


def test_plots_of_a_batch_csv(
    csv_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """From a batch CSV with its scenario: every figure the data allows, 1000 x 750 px, drawn,
    printed one per line; no demand (open loop); position and attitude show the simulated
    states where their axes put them."""
    out = tmp_path / "plots"
    code = plot.main([str(csv_run), "--scenario", str(ALVIN_SCENARIO), "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out.split()
    names = [Path(p).stem for p in printed]
    assert names == [
        "attitude", "position", "track", "velocity", "clearance", "thrusters", "effort", "modes",
    ]  # fmt: skip
    pictures = {}
    for path in map(Path, printed):
        assert path.parent == out
        width = plot.FIG_SIZE[0] * plot.DPI
        if path.stem == "modes":
            assert _pixels(path).shape[1] == width
            continue
        pictures[path.stem] = assert_drawn(path, (int(width), int(plot.FIG_SIZE[1] * plot.DPI)))
    # Different figures are different pictures (not one image written many times).
    assert np.any(pictures["attitude"] != pictures["position"])
    # What they must show: the simulated states (the batch's own, not read back from the CSV),
    # the attitude in degrees.
    result = run_open_loop(load_scenario(ALVIN_SCENARIO))
    run, ctx = load_run(csv_run), plot.context_for(str(ALVIN_SCENARIO))
    position = plot.position_figure(run, ctx)
    assert_curves_at(out / "position.png", position, result.t, result.states[:, :3])
    attitude = plot.attitude_figure(run, ctx)
    degrees = np.degrees(result.states[:, 3:6])
    assert_curves_at(out / "attitude.png", attitude, result.t, degrees)


def test_clearance_is_the_distance_to_the_terrain(csv_run: Path) -> None:
    """The clearance curve is the terrain's distance: 12 m at the start over the 80 m flat,
    and below the altitude (straight down) once the bottom rises ahead (nearest <= vertical)."""
    ctx = plot.context_for(str(ALVIN_SCENARIO))
    run = load_run(csv_run)
    assert ctx.terrain is not None
    nearest = plot.nearest_clearance(ctx.terrain, run.states)
    assert nearest[0] == pytest.approx(12.0)
    assert run.altitude is not None
    assert np.all(nearest <= run.altitude.values[:, 0] + 1e-9)
    # At the end it is over the ridge's first flank, 16.077 m up in 60 m (15.0 deg): the
    # nearest bottom is the altitude times the flank's cosine.
    flank = np.arctan2(80.0 - 63.923, 60.0)
    assert 400.0 < run.states[-1, 0] < 460.0
    assert nearest[-1] == pytest.approx(run.altitude.values[-1, 0] * np.cos(flank), rel=1e-6)


def test_plots_of_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """From a graph bag without a scenario: set points, thrust (actual and commanded), demand
    and the supervisor's modes; no profile terrain needed; the position curves are the bag's."""
    bag = graph_bag(tmp_path / "bag")
    out = tmp_path / "plots"
    assert plot.main([str(bag), "--out", str(out)]) == 0
    names = [Path(p).stem for p in capsys.readouterr().out.split()]
    assert names == [
        "attitude", "position", "track", "velocity", "clearance", "thrusters", "effort", "demand",
        "modes",
    ]  # fmt: skip
    assert_drawn(out / "modes.png", (1000, int((1.2 + 0.6 * 2) * plot.DPI)))
    assert_drawn(out / "thrusters.png", (1000, 750))
    # The bag's states are [2 t, 1, 20 + t] m at t = 0, 0.5, 1, 1.5 s: straight lines by hand.
    t = np.linspace(0.0, 1.5, 31)
    by_hand = np.column_stack([2.0 * t, np.ones_like(t), 20.0 + t])
    position = plot.position_figure(load_run(bag), plot.Context())
    assert_curves_at(out / "position.png", position, t, by_hand)


def test_effort_curves_are_the_running_integrals_of_the_thrust(csv_run: Path) -> None:
    """effort.png's curves are the running integrals of |T| and T^2 per thruster (scipy's
    cumulative trapezoid of the CSV's thrust columns), labelled with the run's effort."""
    run = load_run(csv_run)
    assert run.thrust is not None
    fig = plot.effort_figure(run, plot.context_for(str(ALVIN_SCENARIO)))
    assert fig is not None
    t, thrust = run.thrust.t, run.thrust.values
    k = np.arange(len(t))[plot._thin(len(t))]
    upper, lower = fig.axes[0].get_lines(), fig.axes[1].get_lines()
    assert len(upper) == len(lower) == thrust.shape[1]
    for i, (up, low) in enumerate(zip(upper, lower, strict=True)):
        by_hand = cumulative_trapezoid(np.abs(thrust[:, i]), t, initial=0.0)
        squared = cumulative_trapezoid(thrust[:, i] ** 2, t, initial=0.0)
        assert np.allclose(up.get_ydata(), by_hand[k], rtol=1e-9, atol=1e-9)
        assert np.allclose(low.get_ydata(), squared[k], rtol=1e-9, atol=1e-6)
        assert up.get_label().startswith(f"{run.thrust.names[i]}: {by_hand[-1]:.3g} N s")


def test_effort_skips_repeated_stamps_and_missing_samples(csv_run: Path) -> None:
    """A bag's repeated stamps (the world held at t = 0) and a row lacking a thruster (NaN)
    are left out of the integrals: the same curves as without them."""
    run = load_run(csv_run)
    assert run.thrust is not None
    clean = plot.effort_figure(run, plot.Context())
    t, v = run.thrust.t, run.thrust.values
    gap = np.full((1, v.shape[1]), np.nan)
    dirty_series = dataclasses.replace(
        run.thrust,
        t=np.concatenate([[t[0], t[0]], t[1:5], [t[4]], t[5:]]),
        values=np.vstack([v[:1], v[:1], v[1:5], gap, v[5:]]),
    )
    dirty = plot.effort_figure(dataclasses.replace(run, thrust=dirty_series), plot.Context())
    assert clean is not None
    assert dirty is not None
    for a, b in zip(clean.axes[0].get_lines(), dirty.axes[0].get_lines(), strict=True):
        assert np.array_equal(a.get_ydata(), b.get_ydata())


def test_modes_follow_the_supervisor(tmp_path: Path) -> None:
    """The timeline's spans are the supervisor's changes, the last to the end of the run."""
    run = load_run(graph_bag(tmp_path / "bag"))
    spans = plot.mode_spans(run, plot.Context())
    assert [s[2] for s in spans] == ["manual", "orientation", "manual"]
    assert spans[-1][1] == pytest.approx(1.5)


def test_only_and_bad_arguments(
    csv_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--only picks figures; an unknown figure, file or scenario is one line and exit 2."""
    out = tmp_path / "p"
    assert plot.main([str(csv_run), "--only", "attitude,thrusters", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["attitude.png", "thrusters.png"]
    capsys.readouterr()
    assert plot.main([str(csv_run), "--only", "nothing", "--out", str(out)]) == 2
    assert "plot: error: --only: unknown figure" in capsys.readouterr().err
    assert plot.main([str(tmp_path / "missing.csv")]) == 2
    assert "run: no such file or bag directory" in capsys.readouterr().err
    assert plot.main([str(csv_run), "--scenario", "no_such_scenario"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("plot: error:")
    assert len(err.strip().splitlines()) == 1
