"""Study files (core/study.py) and their draws (core/sampling.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from scipy import stats

from uv_control_nodes.core.sampling import draw
from uv_control_nodes.core.study import Kind, Study, apply_values, load_study, study_from_mapping
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import resolve_scenario_path


def _study(vary: dict[str, Any], **extra: Any) -> Study:
    data = {"scenario": "orientation_step", "samples": 4, "seed": 3, "vary": vary, **extra}
    return study_from_mapping(data, source="s.yaml")


@pytest.mark.parametrize(
    ("data", "field", "value"),
    [
        ({"vary": {"vehicle.inertia": {"relative": 0.3}}, "bogus": 1}, "bogus", "unknown field"),
        ({"vary": {}}, "vary", "{}"),
        ({"vary": {"vehicle.inertia": {"relative": 1.0}}}, "vary.vehicle.inertia.relative", "1.0"),
        (
            {"vary": {"vehicle.mass": {"uniform": [2.0, 1.0]}}},
            "vary.vehicle.mass.uniform[1]",
            "1.0",
        ),
        ({"vary": {"vehicle.mass": {"normal": [6.0, 0.0]}}}, "vary.vehicle.mass.normal[1]", "0.0"),
        ({"vary": {"vehicle.mass": {"beta": [1, 2]}}}, "vary.vehicle.mass", "'beta'"),
        ({"vary": {"vehicle.mass": {"choice": [1.0, "x"]}}}, "vary.vehicle.mass.choice[1]", "'x'"),
        ({"vary": {"vehicle.mass": {"grid": [1.0, 1.0]}}}, "vary.vehicle.mass.grid", "[1.0, 1.0]"),
        ({"vary": {"vehicle.nope": {"relative": 0.1}}}, "vary.vehicle.nope", "not in the file"),
        ({"vary": {"vehicle.inertia[7]": {"relative": 0.1}}}, "vary.vehicle.inertia[7]", "4.0"),
        ({"vary": {"control..wn": {"uniform": [0, 1]}}}, "vary.control..wn", "'control..wn'"),
        ({"vary": {"vehicle.mass": {"relative": 0.1}}, "samples": 0}, "samples", "0"),
        ({"vary": {"vehicle.mass": {"relative": 0.1}}, "seed": -1}, "seed", "-1"),
        ({"vary": {"seed": {"choice": [1, 2]}}}, "vary.seed", "{'choice'"),
        ({"vary": {"vehicle.mass": {"relative": 0.1}}, "scenario": "nope"}, "scenario", "'nope'"),
    ],
)  # fmt: skip
def test_a_bad_study_names_the_field_and_the_value(
    data: dict[str, Any], field: str, value: str
) -> None:
    full = {"scenario": "orientation_step", **data}
    with pytest.raises(ConfigError) as info:
        study_from_mapping(full, source="s.yaml")
    text = str(info.value)
    assert text.startswith(f"s.yaml: {field}:"), text
    assert value in text, text
    assert "\n" not in text


def test_relative_scales_every_element_by_one_factor_and_absolute_sets_the_value() -> None:
    study = _study({
        "vehicle.inertia": {"relative": 0.3},
        "vehicle.thrusters[*].time_constant": {"relative": 0.3},
        "current.velocity_ned[1]": {"uniform": [-0.2, 0.2]},
        "control.poles.wn": {"choice": [0.5, 0.9]},
    })  # fmt: skip
    values = {"vehicle.inertia": 1.25, "vehicle.thrusters[*].time_constant": 0.5,
              "current.velocity_ned[1]": 0.125, "control.poles.wn": 0.9}  # fmt: skip
    scenario, vehicle, terrain = apply_values(study, values, 17)
    assert terrain == {}
    assert vehicle["inertia"] == [5.0, 5.0, 5.0]  # mdl6: 4.0 each
    assert [t["time_constant"] for t in vehicle["thrusters"]] == [1.0, 1.0, 1.0, 0.01, 0.01, 0.01]
    assert scenario["current"]["velocity_ned"] == [0.0, 0.125, 0.0]
    assert scenario["control"]["poles"]["wn"] == 0.9
    assert scenario["seed"] == 17
    assert study.scenario["control"]["poles"]["wn"] == 0.7  # the file's mapping is untouched


def test_a_row_does_not_depend_on_the_study_size_and_the_grid_is_a_full_factorial() -> None:
    vary = {"vehicle.mass": {"uniform": [1.0, 2.0]}, "control.redesign": {"grid": [True, False]},
            "control.poles.wn": {"grid": [0.5, 0.7, 0.9]}}  # fmt: skip
    small, big = _study(vary, samples=2), _study(vary, samples=5)
    assert small.rows == 12
    assert big.rows == 30
    for i in range(small.rows):  # raising samples appends rows: the first 12 are the same
        assert draw(small, i) == draw(big, i)
    rows = [draw(big, i) for i in range(big.rows)]
    points = [(d.values["control.redesign"], d.values["control.poles.wn"]) for d in rows]
    assert sorted(set(points)) == sorted((r, w) for r in (True, False) for w in (0.5, 0.7, 0.9))
    assert all(points.count(p) == 5 for p in set(points))
    # every grid point sees the same draws (and the same scenario seed): a paired comparison
    for d in range(5):
        same = [r for r in rows if r.draw == d]
        assert len(same) == 6
        assert len({r.values["vehicle.mass"] for r in same}) == 1
        assert len({r.scenario_seed for r in same}) == 1
    assert len({r.values["vehicle.mass"] for r in rows}) == 5
    with pytest.raises(ConfigError, match=r"sample: must be in \[0, 30\)"):
        draw(big, 30)


def test_the_draws_follow_their_distributions() -> None:
    study = _study({
        "vehicle.mass": {"uniform": [2.0, 5.0]},
        "vehicle.buoyancy": {"normal": [50.0, 4.0]},
        "vehicle.inertia": {"relative": 0.2},
        "control.poles.wn": {"choice": [0.5, 0.7, 0.9]},
    }, samples=4000)  # fmt: skip
    rows = [draw(study, i).values for i in range(study.rows)]
    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    # Kolmogorov-Smirnov against the named distributions (scipy's, not ours): a wrong
    # distribution of 4000 draws gives p << 1e-3
    assert stats.kstest(col["vehicle.mass"], stats.uniform(2.0, 3.0).cdf).pvalue > 1e-3
    assert stats.kstest(col["vehicle.buoyancy"], stats.norm(50.0, 4.0).cdf).pvalue > 1e-3
    assert stats.kstest(col["vehicle.inertia"], stats.uniform(0.8, 0.4).cdf).pvalue > 1e-3
    counts = [np.sum(col["control.poles.wn"] == v) for v in (0.5, 0.7, 0.9)]
    assert stats.chisquare(counts).pvalue > 1e-3
    # the variables are independent of each other
    assert abs(stats.spearmanr(col["vehicle.mass"], col["vehicle.inertia"]).statistic) < 0.06


def test_a_study_file_reads_a_scenario_beside_it(tmp_path: Path) -> None:
    scenario = yaml.safe_load(Path(load_study_path()).read_text())
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(scenario))
    (tmp_path / "study.yaml").write_text(
        "scenario: ./mine.yaml\nsamples: 2\nvary:\n  vehicle.mass: {relative: 0.1}\n"
    )
    study = load_study(tmp_path / "study.yaml")
    assert study.scenario_path == str(tmp_path / "mine.yaml")
    assert study.variables[0].kind is Kind.RELATIVE
    assert study.text.startswith("scenario: ./mine.yaml")


def load_study_path() -> str:
    """The shipped orientation_step scenario's file."""
    return str(resolve_scenario_path("orientation_step"))
