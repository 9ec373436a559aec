"""Running a study (core/ensemble.py, core/cluster.py): rows against single batch runs, failures
as rows, serial against two Dask workers, resume after an interrupt."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
import yaml
from dask.distributed import LocalCluster
from pandas.testing import assert_frame_equal

from uv_control_nodes.core import ensemble
from uv_control_nodes.core.closed_loop import run_closed_loop
from uv_control_nodes.core.cluster import dask_client, dask_runner
from uv_control_nodes.core.ensemble import TableStore, table_metadata
from uv_control_nodes.core.hull import box_clearance
from uv_control_nodes.core.study import Study, load_study, study_from_mapping
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.terrain import ProfileTerrain
from uv_sim_node.core.vehicle import load_vehicle

ORIENTATION = {
    "scenario": "orientation_step",
    "samples": 3,
    "seed": 5,
    "set": {"duration": 2.0},
    "vary": {
        "vehicle.inertia": {"relative": 0.3},
        "vehicle.thrusters[*].time_constant": {"relative": 0.3},
        "control.redesign": {"grid": [True, False]},
    },
}


def _study(tmp_path: Path, data: dict[str, Any], name: str = "study.yaml") -> Study:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return load_study(path)


def _pitch_study(tmp_path: Path) -> Study:
    """Open loop on mdl6: a pitch moment of 80 N m turns it through 90 deg (a model failure),
    none leaves it at rest; and a mass drawn around 0 that is sometimes invalid."""
    scenario = {
        "vehicle": "mdl6", "duration": 6.0, "dt": 0.01,
        "initial": {"position": [0, 0, 10]},
        "inputs": {"body_wrench": [[0.0, 0, 0, 0, 0, 0.0, 0]]},
    }  # fmt: skip
    (tmp_path / "pitch.yaml").write_text(yaml.safe_dump(scenario))
    return _study(tmp_path, {
        "scenario": "./pitch.yaml", "samples": 6, "seed": 2,
        "vary": {"inputs.body_wrench[0][5]": {"choice": [0.0, 80.0]},
                 "vehicle.r_g[0]": {"normal": [0.0, 0.001]}},
    }, "pitch_study.yaml")  # fmt: skip


def test_a_row_is_the_batch_run_of_its_perturbed_scenario(tmp_path: Path) -> None:
    study = _study(tmp_path, dict(ORIENTATION, controller_model="true"))
    table = ensemble.run_serial(study)
    i = 4
    scen_file, veh_file = ensemble.sample_files(study, i, tmp_path / "rows")
    vehicle = yaml.safe_load(veh_file.read_text())
    nominal = load_vehicle("mdl6")
    factor = table.loc[i, "vehicle.inertia"]
    assert vehicle["inertia"] == pytest.approx(list(np.diag(nominal.inertia) * factor), rel=1e-15)
    scenario = load_scenario(scen_file)
    assert scenario.seed == table.loc[i, "scenario_seed"]
    assert scenario.control["redesign"] is bool(table.loc[i, "control.redesign"])
    result = run_closed_loop(scenario)
    # the final error from the batch run's own arrays: set point minus the true yaw at the last
    # controller sample, in degrees
    k = round(result.sample_t[-1] / scenario.dt)
    for j, axis in enumerate(("roll", "pitch", "yaw")):
        expected = math.degrees(result.setpoints[-1, j] - result.states[k, 3 + j])
        assert table.loc[i, f"final_error_{axis}_deg"] == pytest.approx(expected, abs=1e-12)
    assert table.loc[i, "redesigns"] == result.status.redesigns
    assert (table["status"] == "ok").all()


def test_failing_samples_are_rows_with_their_reason(tmp_path: Path) -> None:
    table = ensemble.run_serial(_pitch_study(tmp_path))
    moment = table["inputs.body_wrench[0][5]"]
    assert (table.loc[moment == 80.0, "status"] == "model_failure").all()
    assert table.loc[moment == 80.0, "reason"].str.contains("pitch").all()
    assert np.isnan(table.loc[moment == 80.0, "final_x_m"]).all()
    ok = table[moment == 0.0]
    assert (ok["status"] == "ok").all()
    assert len(ok) > 0
    assert np.allclose(ok["final_z_m"], 10.0, atol=1e-9)  # at rest: neutral, no thrust


def test_an_invalid_draw_is_a_row_naming_the_field(tmp_path: Path) -> None:
    data = dict(ORIENTATION, vary={"vehicle.thrusters[0].time_constant": {"normal": [0.0, 1.0]}})
    data["samples"] = 6
    study = _study(tmp_path, data)
    ensemble.check_study(study)  # the draws are not the study's errors: the study runs
    table = ensemble.run_serial(study)
    negative = table["vehicle.thrusters[0].time_constant"] <= 0.0
    assert negative.any()
    assert (~negative).any()
    assert (table.loc[negative, "status"] == "invalid").all()
    assert table.loc[negative, "reason"].str.contains(r"thrusters\[0\].time_constant").all()
    assert not table.loc[negative, "reason"].str.contains("/tmp").any()


@pytest.mark.parametrize("per_batch", [None, 1000])
def test_an_open_loop_chunk_stepped_together_gives_the_rows_run_one_by_one(
    tmp_path: Path, per_batch: int | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """run_chunk steps an open-loop study's rows side by side (all at once, or in batches of
    a row or two); each row, failed ones too, is the row run_sample gives alone (one batch
    run each), bit for bit."""
    if per_batch is not None:
        monkeypatch.setattr(ensemble, "MANY_STEPS", per_batch)
    study = _pitch_study(tmp_path)
    together = ensemble.frame(study, ensemble.run_chunk(study, range(study.rows)))
    alone = ensemble.frame(study, [ensemble.run_sample(study, i) for i in range(study.rows)])
    assert set(together["status"]) == {"ok", "model_failure"}
    assert_frame_equal(together, alone, check_exact=True)
    floats = together.select_dtypes("float64").to_numpy()
    assert np.array_equal(
        floats.view(np.uint64), alone.select_dtypes("float64").to_numpy().view(np.uint64)
    )


def test_two_dask_workers_give_the_serial_table_bit_for_bit(tmp_path: Path) -> None:
    study = _pitch_study(tmp_path)
    serial = ensemble.run_serial(study)
    store = TableStore(tmp_path / "out", study, "test")
    with dask_client(2) as client:
        parallel, last = ensemble.run_study(
            store, dask_runner(study, client), rows=study.rows, chunk_size=1
        )
    assert last.ran == study.rows
    assert_frame_equal(serial, parallel, check_exact=True)
    floats = serial.select_dtypes("float64").to_numpy()
    assert np.array_equal(
        floats.view(np.uint64), parallel.select_dtypes("float64").to_numpy().view(np.uint64)
    )


def test_an_interrupted_study_resumes_to_the_same_table(tmp_path: Path) -> None:
    study = _pitch_study(tmp_path)
    full = ensemble.run_serial(study)
    store = TableStore(tmp_path / "out", study, "v-test")
    serial = ensemble.serial_runner(study)

    def interrupted(parts: list[list[int]]) -> Iterator[list[dict[str, Any]]]:
        it = serial(parts)
        yield next(it)
        yield next(it)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        ensemble.run_study(store, interrupted, rows=study.rows, chunk_size=2)
    assert store.done() == {0, 1, 2, 3}
    again = TableStore(tmp_path / "out", study, "v-test")
    table, last = ensemble.run_study(again, serial, rows=study.rows, chunk_size=2)
    assert last.ran == 2  # only the missing rows
    assert_frame_equal(full, table, check_exact=True)
    path = again.write_table(table, csv=True)
    meta = table_metadata(path)
    assert meta["project_version"] == "v-test"
    assert meta["study_text"] == Path(study.source).read_text()
    assert meta["study_sha256"] == study.digest
    assert_frame_equal(pd.read_parquet(path), full, check_exact=True)
    back = pd.read_csv(tmp_path / "out" / "table.csv", keep_default_na=False, na_values=[""])
    assert np.array_equal(
        back["final_x_m"].to_numpy(), full["final_x_m"].to_numpy(), equal_nan=True
    )


def test_a_folder_of_another_study_is_refused(tmp_path: Path) -> None:
    TableStore(tmp_path / "out", _pitch_study(tmp_path), "v")
    other = _study(tmp_path, ORIENTATION)
    with pytest.raises(ConfigError, match="--out: holds the rows of another study"):
        TableStore(tmp_path / "out", other, "v")


def test_the_nominal_sample_is_checked_by_the_scenario_and_vehicle_validators(
    tmp_path: Path,
) -> None:
    bad = dict(ORIENTATION, set={"duration": -1.0})
    with pytest.raises(ConfigError, match=r"duration: must be > 0 \(got -1.0\)"):
        ensemble.check_study(study_from_mapping(bad, source="s.yaml"))
    bad = dict(ORIENTATION, set={"control.poles.zeta": "x"})
    with pytest.raises(ConfigError, match=r"control.poles.zeta"):
        ensemble.check_study(study_from_mapping(bad, source="s.yaml"))


@pytest.mark.parametrize("theta_deg", [0.0, 20.0, -35.0])
def test_the_hull_box_clearance_over_a_flat_bottom(theta_deg: float) -> None:
    terrain = ProfileTerrain(np.array([[-50.0, 30.0], [50.0, 30.0]]))
    th = math.radians(theta_deg)
    hl, hh = 0.743, 0.565
    # the lowest corner of the pitched box is hl |sin| + hh cos below the centre
    expected = 30.0 - 25.0 - (hl * abs(math.sin(th)) + hh * math.cos(th))
    assert box_clearance(terrain, 0.0, 25.0, th, hl, hh) == pytest.approx(expected, abs=1e-12)
    assert box_clearance(terrain, 0.0, 29.9, th, hl, hh) < 0.0  # a corner in the ground


def test_with_the_nominal_model_the_controller_designs_on_the_vehicle_file(tmp_path: Path) -> None:
    study = _study(tmp_path, ORIENTATION)  # controller_model: nominal (the default)
    known = _study(tmp_path, dict(ORIENTATION, controller_model="true"), "known.yaml")
    i = 1
    row = ensemble.run_sample(study, i)
    factor = row["vehicle.inertia"]
    assert abs(factor - 1.0) > 0.01
    scen_file, _ = ensemble.sample_files(study, i, tmp_path / "rows")
    scenario = load_scenario(scen_file)
    factory = ensemble.nominal_model_factory("orientation", "mdl6")
    result = run_closed_loop(scenario, factory)
    assert result.status.model["yaw"]["J"] == pytest.approx(4.0)  # mdl6's file, not the plant's
    k = round(result.sample_t[-1] / scenario.dt)
    expected = math.degrees(result.setpoints[-1, 2] - result.states[k, 5])
    assert row["final_error_yaw_deg"] == pytest.approx(expected, abs=1e-12)
    assert row["final_error_yaw_deg"] != ensemble.run_sample(known, i)["final_error_yaw_deg"]


def test_a_scheduler_address_runs_the_study_on_that_cluster(tmp_path: Path) -> None:
    study = _pitch_study(tmp_path)
    serial = ensemble.run_serial(study)
    # the user's cluster, started by the test
    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=":0") as cluster:
        store = TableStore(tmp_path / "out", study, "test")
        with dask_client(0, cluster.scheduler_address) as client:
            table, _ = ensemble.run_study(
                store, dask_runner(study, client), rows=study.rows, chunk_size=3
            )
            assert len(client.scheduler_info()["workers"]) == 1
    assert_frame_equal(serial, table, check_exact=True)


def test_an_unreachable_scheduler_is_an_error_naming_it() -> None:
    with (
        pytest.raises(ConfigError, match=r"--scheduler: cannot connect"),
        dask_client(0, "tcp://127.0.0.1:9", timeout="1s"),
    ):
        pass


def test_raising_samples_runs_only_the_new_rows_of_the_same_table(tmp_path: Path) -> None:
    study = _study(tmp_path, dict(ORIENTATION, samples=2))  # 2 draws x 2 grid points
    bigger = replace(study, samples=3)
    store = TableStore(tmp_path / "out", study, "v")
    first, _ = ensemble.run_study(store, ensemble.serial_runner(study), rows=4, chunk_size=1)
    store = TableStore(tmp_path / "out", bigger, "v")
    table, last = ensemble.run_study(store, ensemble.serial_runner(bigger), rows=6, chunk_size=1)
    assert last.ran == 2
    assert_frame_equal(table, ensemble.run_serial(bigger), check_exact=True)
    assert_frame_equal(table.head(4), first, check_exact=True)
