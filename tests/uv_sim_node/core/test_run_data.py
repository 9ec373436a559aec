"""run_data: batch CSVs and MCAP bags read back into arrays (values round-trip)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from tests.uv_sim_node.pictures_data import ALVIN_SCENARIO, body_command, graph_bag, write_bag
from uv_sim_node.core.batch import BatchResult, run_open_loop, write_csv
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.run_data import (
    load_bag,
    load_csv,
    load_run,
)
from uv_sim_node.core.scenario import load_scenario

# --------------------------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------------------------


def _result(n: int = 6) -> BatchResult:
    rng = np.random.default_rng(3)
    t = np.arange(n, dtype=np.float64) * 0.1
    states = rng.normal(size=(n, 12))
    thrust = rng.normal(size=(n, 2)) * 100.0
    columns = {
        "thrust_stern": thrust[:, 0],
        "thrust_bow": thrust[:, 1],
        "altitude": np.linspace(12.0, 11.0, n),
        "sp_roll": np.full(n, 0.1),
        "sp_pitch": np.full(n, -0.2),
        "sp_yaw": np.full(n, 0.3),
        "demand_X": np.linspace(0.0, 50.0, n),
        "demand_N": np.linspace(5.0, 0.0, n),
        "estimate_slope": np.linspace(-1.0, 1.0, n),
    }
    return BatchResult(t=t, states=states, thrust=thrust, columns=columns)


def test_csv_round_trip_of_every_known_column(tmp_path: Path) -> None:
    """What batch's write_csv writes comes back: state, thrust, set points, demand, altitude."""
    result = _result()
    path = tmp_path / "run.csv"
    write_csv(result, path)
    run = load_csv(path)
    assert run.kind == "csv"
    assert_allclose(run.t, result.t, rtol=1e-8, atol=1e-12)
    assert_allclose(run.states, result.states, rtol=1e-8, atol=1e-12)
    assert run.thrust is not None
    assert run.thrust.names == ("stern", "bow")
    assert_allclose(run.thrust.values, result.thrust, rtol=1e-8)
    ori = run.setpoints["orientation"]
    assert ori.names == ("roll", "pitch", "yaw")
    assert_allclose(ori.values[0], [0.1, -0.2, 0.3], rtol=1e-8)
    assert "position" not in run.setpoints
    assert run.demand is not None
    assert_allclose(run.demand.column("X"), result.columns["demand_X"], rtol=1e-8)
    assert np.all(np.isnan(run.demand.column("Y")))  # not in the file
    assert run.altitude is not None
    assert_allclose(run.altitude.values[:, 0], result.columns["altitude"], rtol=1e-8)
    assert set(run.extra) == {"estimate_slope"}  # a controller's log value, by name
    assert run.end_time == pytest.approx(0.5)


def test_csv_sonar_and_generic_setpoint_columns(tmp_path: Path) -> None:
    """sonar_<n> / sonar_angle_<n> and a log's <n>_range / <n>_angle become sonar tracks;
    sp_<i> another mode's set point."""
    path = tmp_path / "run.csv"
    header = (
        "t,x,y,z,phi,theta,psi,u,v,w,p,q,r,sonar_sweep,sonar_angle_sweep,sp_1,sp_0,"
        "track_range,track_angle,track_valid,wanted_range"
    )
    rows = [
        "0,1,2,3,0,0,0,0,0,0,0,0,0,10.5,-1.2,7,8,12,-0.9,1,12.2",
        "0.5,1,2,3,0,0,0,0,0,0,0,0,0,nan,-1.0,7,9,33,-0.7,0,12.2",
    ]
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    run = load_csv(path)
    sweep = run.sonars["sweep"]
    assert_allclose(sweep.column("range")[:1], [10.5])
    assert_allclose(sweep.column("valid"), [1.0, 0.0])
    assert_allclose(sweep.column("angle"), [-1.2, -1.0])
    track = run.sonars["track"]  # an autopilot's log of the sonar it steers
    assert_allclose(track.values, [[12.0, 1.0, -0.9], [33.0, 0.0, -0.7]])
    assert "wanted" not in run.sonars  # a range without an angle is just a logged value
    assert "wanted_range" in run.extra
    generic = run.setpoints["setpoint"]
    assert generic.names == ("0", "1")  # in index order, not column order
    assert_allclose(generic.values, [[8.0, 7.0], [9.0, 7.0]])


def test_csv_of_a_real_batch_run(tmp_path: Path) -> None:
    """An ALVIN open-loop batch run written and read back: state and thrust unchanged."""
    result = run_open_loop(load_scenario(ALVIN_SCENARIO))
    path = tmp_path / "alvin.csv"
    write_csv(result, path)
    run = load_run(path)
    assert_allclose(run.states, result.states, rtol=1e-8, atol=1e-9)
    assert run.thrust is not None
    assert run.thrust.names == ("stern", "port_control", "starboard_control")
    assert_allclose(run.thrust.values, result.thrust, rtol=1e-8, atol=1e-9)
    # state_at interpolates linearly between rows.
    mid = 0.5 * (result.states[10] + result.states[11])
    assert_allclose(run.state_at(0.5 * (result.t[10] + result.t[11])), mid, rtol=1e-8)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "t,x,y,z,phi,psi,u,v,w,p,q,r\n0,0,0,0,0,0,0,0,0,0,0,0\n",
            r"header: missing column 'theta'",
        ),
        (
            "t,x,y,z,phi,theta,psi,u,v,w,p,q,r\n0,0,0,0,0,abc,0,0,0,0,0,0,0\n",
            r"row 2\.theta: must be a number \(got 'abc'\)",
        ),
        (
            "t,x,y,z,phi,theta,psi,u,v,w,p,q,r\n1,0,0,0,0,0,0,0,0,0,0,0,0\n"
            "0,0,0,0,0,0,0,0,0,0,0,0,0\n",
            r"row 3\.t: time goes backwards \(got 0\.0\)",
        ),
        ("t,x,y,z,phi,theta,psi,u,v,w,p,q,r\n", r"rows: no data rows"),
        ("t,x,y,z,phi,theta,psi,u,v,w,p,q,r\n0,0\n", r"row 2: has 2 cells, the header 13"),
        ("", r"header: the file is empty"),
    ],
)
def test_bad_csv_is_one_clear_error(tmp_path: Path, text: str, match: str) -> None:
    """A bad CSV names the field (header, row and column) and the value."""
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError, match=match):
        load_csv(path)


def test_missing_run_is_an_error(tmp_path: Path) -> None:
    """A path that is neither a file nor a bag directory is refused by name."""
    with pytest.raises(ConfigError, match=r"run: no such file or bag directory"):
        load_run(tmp_path / "nothing.csv")


# --------------------------------------------------------------------------------------------
# Bags
# --------------------------------------------------------------------------------------------


def test_bag_round_trip(tmp_path: Path) -> None:
    """Every topic of a hand-made graph bag comes back with its values, by header stamp."""
    run = load_run(graph_bag(tmp_path / "bag"))
    assert run.kind == "bag"
    assert_allclose(run.t, [0.0, 0.5, 1.0, 1.5])  # sorted by stamp
    assert_allclose(run.states[:, 0], [0.0, 1.0, 2.0, 3.0])
    assert_allclose(run.states[:, 4], [0.0, 0.05, 0.1, 0.15])
    assert_allclose(run.states[2], [2.0, 1.0, 21.0, 0.01, 0.1, -0.5, 0.5, 0, 1.0, 0, 0.02, 0])
    assert run.thrust is not None
    assert run.thrust.names == ("stern", "port_control")  # from the thruster command
    assert_allclose(run.thrust.values[:, 0], [0.0, 5.0, 10.0, 15.0])
    assert run.thrust_command is not None
    assert_allclose(run.thrust_command.values, [[100.0, -50.0], [80.0, 0.0]])
    assert run.altitude is not None
    assert_allclose(run.altitude.values[:, 0], [10.0, 9.5, 9.0, 8.5])
    ori = run.setpoints["orientation"]
    assert_allclose(ori.t, [0.2])
    assert_allclose(ori.values, [[0.0, 0.3, -0.5]])
    pos = run.setpoints["position"]
    assert pos.names == ("x", "y", "z")
    assert np.isnan(pos.values[0, 0])
    assert np.isnan(pos.values[0, 1])
    assert pos.values[0, 2] == 25.0
    assert [(m.mode, m.reason) for m in run.modes] == [
        ("manual", ""),
        ("orientation", ""),
        ("manual", "operator"),  # the repeated latched status is one change
    ]
    assert_allclose([m.t for m in run.modes], [0.0, 0.6, 1.2], atol=1e-9)
    assert run.end_time == pytest.approx(1.5)
    spans = run.mode_spans()
    assert [s[2] for s in spans] == ["manual", "orientation", "manual"]
    assert_allclose([s[:2] for s in spans], [[0.0, 0.6], [0.6, 1.2], [1.2, 1.5]], atol=1e-9)
    a = run.sonars["A"]
    assert_allclose(a.column("range")[:1], [12.5])
    assert_allclose(a.column("valid"), [1.0, 0.0])  # +Inf: no echo
    assert np.all(np.isnan(a.column("angle")))  # sensor_msgs/Range has no angle
    sweep = run.sonars["sweep"]
    assert len(sweep) == 2  # the vehicle side, not the one surface copy
    assert_allclose(sweep.column("angle"), [-1.0, -0.8])
    assert_allclose(sweep.column("valid"), [1.0, 0.0])
    assert run.demand is not None
    assert_allclose(run.demand.values, [[300.0, 0.0, 0.0, 0.0, 0.0, -20.0]])


def test_bag_without_state_is_refused(tmp_path: Path) -> None:
    """A bag with no /sim/state cannot be drawn: one line naming the topic."""
    path = write_bag(
        tmp_path / "bag",
        {
            "/surface/body_command": (
                "uv_msgs/msg/BodyCommand",
                [(0.1, body_command(0.1, 1.0, 0.0))],
            )
        },
    )
    with pytest.raises(ConfigError, match=r"/sim/state: no messages in the bag"):
        load_bag(path)


def test_directory_that_is_not_a_bag_is_refused(tmp_path: Path) -> None:
    """A directory without a bag's metadata is a clear error, not a traceback."""
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=r"bag: no metadata\.yaml"):
        load_run(tmp_path / "empty")
    bag = graph_bag(tmp_path / "bag")
    next(bag.glob("*.mcap")).write_bytes(b"not an mcap file")
    with pytest.raises(ConfigError, match=r"bag: cannot read"):
        load_run(bag)
