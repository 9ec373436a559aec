"""The ALVIN autopilot over the four ~1200 m terrains (report ch. 7), in batch, with criteria.

Everything is measured from the true state against the terrain (``alvin_cases``), not from the
autopilot's estimates. The criteria and their reasons (docs/alvin_autopilot.md):

* **No contact**: the hull's box (7.01 x 2.59 m about the CB) stays > 0.5 m above the bottom.
* **Band on straight segments** (vehicle and beams away from every corner of the profile): the
  relay acts on every 2 Hz track ping and its rest rule stops the motion inside the dead zone
  D, so ``|range - wanted| <= D_smooth + q + T_ping w_max / sin(grazing)``: D on a smooth
  bottom (0.55 m), the 0.1 m quantum, and what the range moves between two pings at ALVIN's
  top vertical speed (0.49 m/s up, 0.5 s, seen along a 45 deg beam): 1.0 m. The rough bottom
  (1.2 m segments) has no such stretch: there the test asserts that no sample is judged.
* **Band over the whole run**: at a corner where the slope rises by d_alpha the beam keeps its
  old aim until the next fit, and meets the new slope at grazing+d_alpha: at the wanted
  clearance it reads ``L sin(g) / sin(g + d_alpha)``; with the widest dead zone (the cap,
  1.5 m) ``range - wanted >= -(L (1 - sin(g) / sin(g + d_alpha_max)) + D_cap)``. Above, the
  readings beyond 40 ft are untrusted by definition; they may be at most 5 % of the run.
* **Slope** within 5 deg of the true slope for every fit whose echoes all lie on one straight
  segment.
* **Switchings**: 0 on the level bottom (started at the wanted clearance); elsewhere at most
  9 per minute (one push-off-brake-off correction, 4 switchings, per ~27 s); the hysteresis
  must lower the report's relay's (against the same run with H = 0); and on every level
  stretch the servo comes to rest (zero switchings from 24 s after the sonars see only it).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from alvin_cases import BEAM_REACH, CORNER_MARGIN, AlvinMetrics, level_stretches, measure_run
from effort_cases import check_effort

from uv_control_nodes.core.closed_loop import ClosedLoopResult, run_closed_loop
from uv_control_nodes.core.run_summary import closed_loop_summary
from uv_sim_node.core.effort import thruster_effort
from uv_sim_node.core.scenario import Scenario, load_scenario
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle

GRAZING = math.radians(45.0)
WANTED = 10.5  # m, the scenarios' wanted track range
STRAIGHT_BAND = 0.55 + 0.1 + 0.5 * 0.49 / math.sin(GRAZING)  # m, see the module docstring
D_CAP = 1.5  # m, BandSettings.max_dead_zone
MAX_SWITCHINGS_PER_MINUTE = 9.0  # one correction (push, off, brake, off) per ~27 s
# m, the shortest segment on which a sample can be away from every corner (alvin_cases)
STRAIGHT_STRETCH = 2.0 * (BEAM_REACH + CORNER_MARGIN)

# Shortened where the criterion allows: (initial x, depth of the body origin, duration s).
CUTS: dict[str, tuple[float, float, float] | None] = {
    "alvin_flat": (10.0, 51.8, 300.0),
    "alvin_ramps": None,  # every ramp
    "alvin_ridge": (330.0, 71.8, 750.0),  # flat, both flanks and the crest, flat
    "alvin_rough": (10.0, 48.9, 1000.0),
}


def _scenario(name: str, **control: Any) -> Scenario:
    scenario = load_scenario(name)
    cut = CUTS[name]
    if cut is not None:
        x0, z0, duration = cut
        initial = dataclasses.replace(
            scenario.initial, position=np.array([x0, 0.0, z0], dtype=float)
        )
        scenario = dataclasses.replace(scenario, initial=initial, duration=duration)
    if control:
        scenario = dataclasses.replace(scenario, control={**scenario.control, **control})
    return scenario


_RUNS: dict[str, tuple[Scenario, ClosedLoopResult, AlvinMetrics]] = {}


def _run(name: str) -> tuple[Scenario, ClosedLoopResult, AlvinMetrics]:
    if name not in _RUNS:
        scenario = _scenario(name)
        result = run_closed_loop(scenario)
        _RUNS[name] = (scenario, result, measure_run(scenario, result))
    return _RUNS[name]


def _max_concave_change(name: str) -> float:
    """rad, the largest rise of the true slope within one beam reach (16 m) along the path."""
    terrain = load_terrain(load_scenario(name).terrain)
    x0, x1 = terrain.x_range
    xs = np.arange(x0, x1 - 16.0, 0.5)
    slopes = np.array([terrain.slope_at(float(x)) for x in xs])
    ahead = np.array([terrain.slope_at(float(x) + 16.0) for x in xs])
    return math.radians(max(0.0, float(np.max(ahead - slopes)), float(np.max(np.diff(slopes)))))


def _longest_segment(name: str) -> float:
    """m, the longest straight segment of the scenario's terrain (along x)."""
    points = load_terrain(load_scenario(name).terrain).points
    return float(np.max(np.diff(points[:, 0])))


def _report(name: str, m: AlvinMetrics) -> str:
    se = m.slope_errors
    worst = float(np.abs(se).max()) if se.size else math.nan
    return (
        f"{name}: hull clearance min {m.min_hull_clearance:.2f} m; range - wanted "
        f"[{m.band_all[0]:.2f}, {m.band_all[1]:.2f}] m (straight [{m.band_straight[0]:.2f}, "
        f"{m.band_straight[1]:.2f}]); slope error max {worst:.2f} deg over {se.size} fits; "
        f"{m.switchings_per_minute:.2f} switchings/min; {m.realtime_factor:.0f}x real time"
    )


@pytest.mark.parametrize("name", list(CUTS))
def test_no_contact_and_no_trouble(name: str) -> None:
    """The hull never comes within 0.5 m of the bottom; the autopilot never gives up."""
    _, _, m = _run(name)
    print(_report(name, m))
    assert m.min_hull_clearance > 0.5, _report(name, m)
    assert not m.trouble, _report(name, m)


@pytest.mark.parametrize("name", list(CUTS))
def test_track_range_band(name: str) -> None:
    """Range along the track sonar: within the straight and whole-run bands of the docstring."""
    _, result, m = _run(name)
    report = _report(name, m)
    longest = _longest_segment(name)
    if longest >= STRAIGHT_STRETCH:
        # flat, ramps, ridge: the run crosses stretches away from every corner; judge them.
        assert not math.isnan(m.band_straight[0]), f"{report}; no straight sample"
        assert -STRAIGHT_BAND <= m.band_straight[0] <= m.band_straight[1] <= STRAIGHT_BAND, report
    else:
        # alvin_rough: 1000 segments of 1.2 m; every sample is near a corner, so the straight
        # band's premise (one straight bottom under the beams) never holds and it judges no
        # sample. The whole-run band below is the criterion there.
        assert math.isnan(m.band_straight[0]), f"{report}; longest segment {longest:.1f} m"
    d_alpha = _max_concave_change(name)
    low = -(WANTED * (1.0 - math.sin(GRAZING) / math.sin(GRAZING + d_alpha)) + D_CAP)
    assert m.band_all[0] >= low, (
        f"{report}; bound {low:.2f} m (d_alpha {math.degrees(d_alpha):.1f} deg)"
    )
    untrusted = float(np.mean(result.log["track_trusted"] < 0.5))
    assert untrusted <= 0.05, f"{report}; untrusted {untrusted:.1%}"


def test_only_the_rough_bottom_has_no_straight_stretch() -> None:
    """The straight-segment criteria apply on every terrain but the rough one, whose longest
    segment (1.2 m) is far shorter than the 48 m a sample away from every corner needs."""
    short = {name: _longest_segment(name) for name in CUTS}
    assert [n for n, length in short.items() if length < STRAIGHT_STRETCH] == ["alvin_rough"]
    assert short["alvin_rough"] == pytest.approx(1.2, abs=1e-9)


@pytest.mark.parametrize("name", ["alvin_flat", "alvin_ramps", "alvin_ridge"])
def test_slope_estimate_on_straight_segments(name: str) -> None:
    """Every fit over one straight segment is within 5 deg of its true slope."""
    _, _, m = _run(name)
    assert m.slope_errors.size >= 40, _report(name, m)
    assert np.all(np.abs(m.slope_errors) <= 5.0), _report(name, m)


@pytest.mark.parametrize("name", list(CUTS))
def test_switchings_per_minute(name: str) -> None:
    """None on the level bottom, at most 9 a minute over ramps, ridge and rough bottom."""
    _, _, m = _run(name)
    if name == "alvin_flat":
        assert m.switchings_per_minute == 0.0, _report(name, m)
    else:
        assert 0.0 < m.switchings_per_minute <= MAX_SWITCHINGS_PER_MINUTE, _report(name, m)


# Measured 2026-12-17 (test_effort_bounds.py's margins): the vertical props' (port = starboard)
# integral |T| N s, T^2 N^2 s, reversals/min, saturated s (bang-bang: saturated when on).
ALVIN_EFFORT = {
    "alvin_ridge": {"port_control": (38438.0, 10220929, 0.55, 64.08)},
    "alvin_ramps": {"port_control": (82140.0, 21527806, 1.69, 111.08)},
    "alvin_rough_level": {"port_control": (66755.4, 17214616, 2.37, 69.48)},
}

# The whole runs: every level stretch after a feature (issue 12). The numbers of stretches are
# the terrains' (ridge: before and after it; ramps: the five flats; rough_level: the last 400 m).
REST_RUNS = {"alvin_ridge": 2, "alvin_ramps": 5, "alvin_rough_level": 1}


@pytest.mark.parametrize("name", list(REST_RUNS))
def test_the_servo_comes_to_rest_on_every_level_stretch(name: str) -> None:
    """Once the sonars have seen only a level bottom for four sweep periods (24 s): zero
    switchings to the end of the stretch and the range inside the dead zone, after any
    feature (the report's relay alone hunts there for the rest of the run: 5.85 a minute
    after the ridge). Measured: the last switching 5-19 s after the sonars see only the level
    bottom (docs/alvin_autopilot.md: the issue's 12 s is met on two of six stretches).
    """
    if name in CUTS and CUTS[name] is None:  # the whole run is the other tests' too
        scenario, result, _ = _run(name)
    else:
        scenario = load_scenario(name)
        result = run_closed_loop(scenario)
    check_effort(closed_loop_summary(scenario, result), ALVIN_EFFORT[name])
    stretches = level_stretches(scenario, result)
    assert len(stretches) == REST_RUNS[name], [(s.x0, s.x1) for s in stretches]
    log = result.log
    for s in stretches:
        k = s.samples
        switched = float(log["switchings"][k[-1]] - log["switchings"][k[0]])
        err = np.abs(log["track_range"][k] - log["wanted_range"][k])
        where = f"x {s.x0:.0f}-{s.x1:.0f} m, t {s.t0:.0f}-{s.t1:.0f} s"
        assert switched == 0.0, f"{where}: {switched:.0f} switchings"
        # At rest the vertical props spend nothing (ALVIN is neutral: holding needs 0 N), but
        # for the tail of the props' lag decaying from the last correction (~1e-9 N s).
        vehicle = load_vehicle(scenario.vehicle)
        for e in thruster_effort(result.t, result.thrust, vehicle.thrusters, (s.t0, s.t1)):
            if e.name != "stern":
                assert e.abs_integral < 1e-3, f"{where}: {e.name} spent {e.abs_integral:.3g} N s"
        assert np.all(err < log["dead_zone"][k]), f"{where}: |range error| up to {err.max():.2f} m"


def test_hysteresis_lowers_switchings_of_the_reports_relay_on_the_rough_bottom() -> None:
    """The report's relay (``predict_stop: false``, on the range alone) over the rough bottom
    switches more often with H = 0: TANG's hysteresis is doing its work where the relay's off
    threshold acts. (With the rest manoeuvre the relay only starts corrections and H sets the
    rest window, rest_manoeuvre.)"""
    plain = {"predict_stop": False}
    with_h_run = _scenario("alvin_rough", **plain)
    with_h = measure_run(with_h_run, run_closed_loop(with_h_run))
    scenario = _scenario(
        "alvin_rough", **plain, band={"min_hysteresis": 0.0, "hysteresis_per_noise": 0.0}
    )
    without = measure_run(scenario, run_closed_loop(scenario))
    w, wo = with_h.switchings_per_minute, without.switchings_per_minute
    print(f"with H {w:.2f}/min, H = 0 {wo:.2f}/min")
    assert wo > 1.1 * w


def test_aiming_with_the_fitted_offset_drifts_into_the_bottom() -> None:
    """MATH with the fitted C (the literal reading) over the ridge: the clearance is held by
    nothing and the hull reaches the bottom (or the autopilot gives up); the shipped aim, with
    the wanted clearance's offset, keeps it (measured: -2.5 m against +3.8 m)."""
    _, _, shipped = _run("alvin_ridge")
    scenario = _scenario("alvin_ridge", aim_offset="fitted")
    literal = measure_run(scenario, run_closed_loop(scenario))
    worst, ours = literal.min_hull_clearance, shipped.min_hull_clearance
    print(f"hull clearance: fitted C {worst:.2f} m, shipped {ours:.2f} m")
    assert worst < 0.5 or literal.trouble
    assert ours > 0.5
