"""The bottom follower's parts (report ch. 6): along-track observer, bottom map, set points,
the control section, trouble, and the controller's update on hand-made measurements."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.bottom_follow import BottomFollower, parse_control
from uv_control_nodes.core.bottom_follow_section import BottomFollowConfig
from uv_control_nodes.core.bottom_map import BottomMap
from uv_control_nodes.core.measurement import Measurement, SonarEcho
from uv_control_nodes.core.position import axis_plants
from uv_control_nodes.core.track_observer import TrackObserver
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.vehicle import load_vehicle

RCV = load_vehicle("rcv150")
H = 0.1


def test_track_observer_error_decays_at_the_placed_poles() -> None:
    """From fix to fix the estimate error obeys Phi_M (I - Lc C), whose eigenvalues are placed."""
    obs = TrackObserver(axis_plants(RCV)[0], H, 10, (0.5, 0.4, 0.15), 0.05)
    eig = np.sort(np.linalg.eigvals(obs.fix_error_matrix()).real)
    assert_allclose(eig, np.sort(obs.fix_poles), atol=1e-9)
    # The integrators at exp(-rate * 1 s) for the two slowest rates; the drag mode at rest
    # (C/m = 263/481 = 0.55 1/s) is already faster than the third rate, 0.5 1/s: left in place.
    plant = axis_plants(RCV)[0]
    drag_mode = math.exp(-plant.damping(0.0, 0.05) / plant.mass * 1.0)
    expected = [math.exp(-0.15), math.exp(-0.4), drag_mode]
    assert_allclose(np.sort(obs.fix_poles)[::-1], expected, rtol=1e-9)


def test_track_observer_finds_speed_and_current() -> None:
    """A 1-D plant m u' = F - c|u - uc|(u - uc) in a 0.15 m/s current, fixes at 1 Hz with 0.3 m
    noise: speed within 0.05 m/s and current within 0.05 m/s after 120 s."""
    plant = axis_plants(RCV)[0]
    obs = TrackObserver(plant, H, 10, (0.5, 0.4, 0.15), 0.05)
    rng = np.random.default_rng(3)
    m, c, uc = plant.mass, plant.drag_quadratic, -0.15
    x, u, thrust = 0.0, 0.0, 0.0
    errors = []
    for k in range(1500):
        if k % 10 == 0:
            obs.correct(x + rng.normal(0.0, 0.3))
        demand = 600.0
        obs.predict(thrust)
        for _ in range(10):  # the true plant at 10 ms, the thrust through its 0.3 s lag
            rel = u - uc
            u += 0.01 * (thrust - c * abs(rel) * rel) / m
            x += 0.01 * u
            thrust += (demand - thrust) * (0.01 / plant.lag)
        if k > 1200:
            errors.append(obs.x_hat[1:] - [u, uc])
    err = np.abs(np.array(errors)).max(axis=0)
    assert err[0] < 0.05, err
    assert err[1] < 0.05, err


def _flat(s0: float, s1: float, z: float, m: BottomMap, name: str = "C") -> None:
    for s in np.arange(s0, s1, 0.1):
        m.add(name, float(s), z, 0.0, down=True)


def test_map_clearance_to_a_flat_bottom_and_a_wall() -> None:
    """Hand cases: 3 m above a flat (normal up); 2 m from a wall ahead (normal back)."""
    m = BottomMap(memory=30.0, window=20.0, gap=1.5, extend=1.0, spacing=0.05)
    _flat(-5.0, 5.0, 10.0, m)
    c, ns, nz = m.clearance(0.0, 10.0 - 3.0 - 0.565, 0.743, 0.565)
    assert_allclose([c, ns, nz], [3.0, 0.0, -1.0], atol=1e-9)
    w = BottomMap(memory=30.0, window=20.0, gap=1.5, extend=0.0, spacing=0.05)
    for z in np.arange(0.0, 10.0, 0.1):
        w.add("A", 2.743, float(z), 0.0, down=False)
    c, ns, nz = w.clearance(0.0, 5.0, 0.743, 0.565)
    assert_allclose([c, ns, nz], [2.0, -1.0, 0.0], atol=1e-9)


def test_map_extends_only_where_the_bottom_goes_on() -> None:
    """A rising front of C is extended ahead; a level one (the lip of a drop) is not; a level
    sonar's track going down a wall is extended down, one going up (a crest) is not."""
    rising = BottomMap(30.0, 20.0, 1.5, 1.0, spacing=0.05)
    for s in np.arange(0.0, 2.0, 0.1):
        rising.add("C", float(s), 10.0 - math.tan(math.radians(30.0)) * s, 0.0, down=True)
    assert rising.polylines()[0][-1, 0] == pytest.approx(1.9 + math.cos(math.radians(30.0)))
    level = BottomMap(30.0, 20.0, 1.5, 1.0, spacing=0.05)
    _flat(0.0, 2.0, 10.0, level)
    assert len(level.polylines()[0]) == 20
    down = BottomMap(30.0, 20.0, 1.5, 1.0, spacing=0.05)
    for z in np.arange(0.0, 2.0, 0.1):
        down.add("B", 0.0, float(z), 0.0, down=False)
    assert down.polylines()[0][-1, 1] == pytest.approx(1.9 + 1.0)
    up = BottomMap(30.0, 20.0, 1.5, 1.0, spacing=0.05)
    for z in np.arange(2.0, 0.0, -0.1):
        up.add("A", 0.0, float(z), 0.0, down=False)
    assert len(up.polylines()[0]) == 20


def test_map_breaks_tracks_at_jumps_and_forgets() -> None:
    """A beam jumping 8 m (over an edge) starts a new piece; old and far points are dropped."""
    m = BottomMap(memory=5.0, window=10.0, gap=1.5, extend=0.0, spacing=0.05)
    _flat(0.0, 1.0, 10.0, m)
    m.add("C", 1.1, 18.0, 1.0, down=True)
    assert [len(p) for p in m.polylines()] == [10, 1]
    m.prune(t=5.5, s_now=0.0)  # the points at t = 0 are 5.5 s old
    assert [len(p) for p in m.polylines()] == [1]
    m.prune(t=5.5, s_now=20.0)
    assert m.polylines() == []
    assert math.isnan(m.clearance(0.0, 0.0, 0.7, 0.5)[0])


def _controller(**kw: object) -> BottomFollower:
    return BottomFollower(RCV, BottomFollowConfig(**kw))  # type: ignore[arg-type]


def _level_measurement(t: float, depth: float, down_range: float | None) -> Measurement:
    echoes = {}
    for name, angle in (("A", 0.0), ("B", math.pi), ("C", -math.pi / 2), ("D", -math.pi / 2)):
        r = down_range if name in ("C", "D") else None
        echo = SonarEcho(t - 0.05, 30.0 if r is None else r, r is not None, r is not None, angle)
        echoes[name] = (echo,)
    fix = np.array([0.0, 0.0, depth]) if round(t / H) % 10 == 0 else None
    return Measurement(t, np.zeros(3), np.zeros(3), depth, fix, echoes)


def test_too_low_climbs_and_too_high_descends() -> None:
    """Over a flat bottom: 1 m too close asks for an upward force, 1 m too far a downward one
    (NED: Z < 0 is up), beyond the net buoyancy the loop feeds forward."""
    buoy = RCV.buoyancy - RCV.weight
    for rng, sign in ((2.0 + 0.015, -1.0), (4.0 + 0.015, 1.0)):
        bf = _controller()
        w = np.zeros(6)
        for k in range(5):
            w = bf.update(_level_measurement(k * H, 20.0, rng))
        assert bf.terrain_type == 2
        assert sign * (w[2] - buoy) > 50.0, w


def test_setpoints_accepted_and_refused() -> None:
    """Good set points are taken (NaN depth/yaw keep); bad ones refused by name, last kept."""
    bf = _controller()
    assert bf.set_setpoint([4.0, 0.2]) == ""
    assert bf.set_setpoint([4.0, 0.2, math.nan, math.nan]) == ""
    assert bf.set_setpoint([4.0, 0.2, 25.0, 0.5]) == ""
    bads = (
        ([math.nan, 0.2], "distance"), ([-1.0, 0.2], "distance"), ([50.0, 0.2], "distance"),
        ([3.0, -0.1], "speed"), ([3.0, 5.0], "speed"), ([3.0, 0.2, -2.0, 0.0], "depth"),
        ([3.0, 0.2, 20.0, math.inf], "yaw"), ([1.0, 2.0, 3.0], "2 or 4"),
    )  # fmt: skip
    for bad, word in bads:
        reason = bf.set_setpoint(bad)
        assert word in reason, reason
        assert bf.status().reason == reason
    assert bf.status().setpoint[:2] == (4.0, 0.2)


def test_trouble_when_no_echo_too_long_and_when_too_close() -> None:
    """No valid echo for longer than sonar_timeout, and clearance under the margin."""
    bf = _controller(sonar_timeout=1.0)
    for k in range(15):
        bf.update(_level_measurement(k * H, 20.0, None))
    rep = bf.report()
    assert rep.trouble
    assert "sonar invalid too long" in rep.reason
    assert rep.terrain_type == 0
    assert rep.sonar_valid == (False, False, False, False)
    assert bf.status().reason == rep.reason
    near = _controller()
    near.update(_level_measurement(0.0, 20.0, 0.8))
    rep = near.report()
    assert rep.trouble
    assert "clearance below the margin" in rep.reason, rep.reason
    assert rep.clearance == pytest.approx(0.8, abs=1e-9)  # the hull ends at the C/D mounts


def test_yaw_is_held() -> None:
    """A yaw set point 0.3 rad to starboard of the heading asks for a positive yaw moment."""
    bf = _controller(yaw=0.3)
    w = bf.update(_level_measurement(0.0, 20.0, 3.0))
    assert w[5] > 0.0
    assert w[1] == 0.0
    assert w[3] == 0.0
    assert w[4] == 0.0


def test_a_vehicle_without_the_sonars_is_refused() -> None:
    """ALVIN has no sonars A-D: refused, naming them."""
    with pytest.raises(DesignError, match="lacks the bottom-following sonar"):
        BottomFollower(load_vehicle("alvin"))


def test_parse_control_defaults_and_rows() -> None:
    """Defaults, degrees to radians, 3- and 5-number rows (NaN fill)."""
    cfg = parse_control({"mode": "bottom_follow", "yaw_deg": 90.0,
                         "setpoints": [[0.0, 3.0, 0.3], [10.0, 4.0, 0.2]]}, "s.yaml")  # fmt: skip
    assert cfg.yaw == pytest.approx(math.pi / 2)
    assert cfg.setpoints.shape == (2, 4)
    assert np.isnan(cfg.setpoints[:, 2:]).all()
    cfg5 = parse_control({"mode": "bottom_follow", "setpoints": [[0.0, 3.0, 0.3, 20.0, 90.0]]}, "")
    assert_allclose(cfg5.setpoints[0], [3.0, 0.3, 20.0, math.pi / 2])
    assert cfg.sample_time == 0.1
    assert cfg.euler_noise == 0.0


@pytest.mark.parametrize(
    ("data", "field"),
    [({"distanse": 3.0}, "control.distanse"), ({"distance": -1.0}, "control.distance"),
     ({"speed": 9.0}, "control.speed"), ({"sample_time": 0.01}, "control.sample_time"),
     ({"poles": {"x": {"wn": 0.0}}}, "control.poles.x.wn"),
     ({"hysteresis": {"confirm": 0}}, "control.hysteresis.confirm"),
     ({"trouble": {"sonar_timeout": 0.0}}, "control.trouble.sonar_timeout"),
     ({"setpoints": [[0.0, 3.0]]}, "control.setpoints[0]"),
     ({"setpoints": [[0.0, 3.0, 0.3], [0.0, 3.0, 0.3]]}, "control.setpoints[1][0]"),
     ({"setpoints": [[0.0, "x", 0.3]]}, "control.setpoints[0][1]"),
     ({"observer_rates": [0.1, 0.2]}, "control.observer_rates")],
)  # fmt: skip
def test_parse_control_refusals_name_the_field(data: dict[str, object], field: str) -> None:
    """Each bad field is refused with a one-line ConfigError naming it."""
    with pytest.raises(ConfigError) as info:
        parse_control({"mode": "bottom_follow", **data}, "s.yaml")
    assert info.value.field == field, str(info.value)
    assert "\n" not in str(info.value)


def test_map_thins_points_closer_than_the_spacing() -> None:
    """Echoes of a hovering vehicle (the same spot) are stored once per spacing."""
    m = BottomMap(memory=30.0, window=20.0, gap=1.5, extend=0.0, spacing=0.1)
    for k in range(50):
        m.add("C", 0.002 * k, 10.0, 0.1 * k, down=True)  # 2 mm a ping: 0.098 m in all
    assert len(m) == 1
    m.add("C", 0.15, 10.0, 5.0, down=True)
    assert len(m) == 2


def test_without_a_distance_the_clearance_at_entry_is_held() -> None:
    """A section without ``distance`` holds the clearance seen first (no jump on entry)."""
    cfg = parse_control({"mode": "bottom_follow"}, "")
    assert math.isnan(cfg.distance)
    bf = BottomFollower(RCV, cfg)
    assert math.isnan(bf.status().setpoint[0])
    bf.update(_level_measurement(0.0, 20.0, 4.2))
    assert bf.status().setpoint[0] == pytest.approx(4.2)
    assert bf.report().distance_setpoint == pytest.approx(4.2)
