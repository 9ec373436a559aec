"""Running a study: one batch run per row, serially or on a Dask cluster, into one table.

Row ``i`` is the batch run (:func:`~uv_sim_node.core.batch.run_open_loop` or
:func:`~uv_control_nodes.core.closed_loop.run_closed_loop`, the cores ``scripts/batch.sh``
runs) of the study's scenario with draw ``i``'s values (:mod:`~uv_control_nodes.core.sampling`)
applied to the scenario, its vehicle file and its terrain file
(:func:`~uv_control_nodes.core.study.apply_values`; the controller made from the nominal vehicle
file unless the study says ``controller_model: true``), measured by
:mod:`~uv_control_nodes.core.run_metrics`. A row depends only on the study and
``i``: the serial table and the table of any number of workers are equal bit for bit.

A run that fails is a row too: ``status`` says how (``model_failure``: the model could not go
on, batch's exit code 3; ``invalid``: the drawn values make a bad scenario or vehicle, batch's
exit code 2; ``error``: another error of the cores) and ``reason`` gives the message; its
figures are NaN. ``reason`` of a run that finished is the controller's own (a trouble or
refusal reason; "" when none).

Rows are written in parts as tasks finish (``OUT/parts/``), so a study that is interrupted
keeps what was done and, run again with the same ``OUT``, runs only the rows that are missing
(:class:`TableStore`); the table (``OUT/table.parquet``) is the parts sorted by row, with the
project's version and the study file in its metadata.
"""

from __future__ import annotations

import importlib
import json
import math
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from uv_control_nodes.core.closed_loop import (
    EXTERNAL_MODES,
    ControllerFactory,
    control_from_mapping,
    orientation_controller,
    position_controller,
    run_closed_loop,
)
from uv_control_nodes.core.measurement import BodyController
from uv_control_nodes.core.run_metrics import closed_loop_metrics, metric_names, open_loop_metrics
from uv_control_nodes.core.sampling import draw
from uv_control_nodes.core.study import Study, apply_values
from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.batch_many import run_open_loop_many
from uv_sim_node.core.errors import ConfigError, ModelError, UvError
from uv_sim_node.core.scenario import Scenario, scenario_from_mapping
from uv_sim_node.core.simulation import MANY_STEPS
from uv_sim_node.core.terrain import ProfileTerrain, load_terrain
from uv_sim_node.core.vehicle import VehicleParams, load_vehicle, parse_vehicle

__all__ = [
    "STATUSES",
    "Progress",
    "Runner",
    "TableStore",
    "check_study",
    "chunks",
    "columns",
    "frame",
    "mode_factory",
    "nominal_model_factory",
    "nominal_scenario",
    "run_chunk",
    "run_sample",
    "run_serial",
    "run_study",
    "sample_files",
    "serial_runner",
    "steps_per_row",
    "table_metadata",
]

STATUSES = ("ok", "model_failure", "invalid", "error")
META_KEY = b"uv_study"
_TMP = "<sample>"
_DUMPER: Any = getattr(
    yaml, "CSafeDumper", yaml.SafeDumper
)  # a failing sample's temporary folder, as its reason shows it


@dataclass(frozen=True)
class Progress:
    """Where a study is.

    Args:
        done: rows in the table so far (resumed ones included).
        total: rows of the study.
        ran: rows run in this call.
        failed: rows run in this call whose status is not ``ok``.
        wall: s since this call started.
    """

    done: int
    total: int
    ran: int
    failed: int
    wall: float

    @property
    def rate(self) -> float:
        """Rows per wall second in this call."""
        return self.ran / self.wall if self.wall > 0.0 else 0.0

    @property
    def eta(self) -> float:
        """s of wall time left at the rate so far (inf before a row is done)."""
        return (self.total - self.done) / self.rate if self.rate > 0.0 else math.inf


def nominal_scenario(study: Study) -> Scenario:
    """The scenario with ``set`` applied and no variable changed (checked)."""
    scenario, _, _ = apply_values(study, {}, None)
    return scenario_from_mapping(scenario, source=study.scenario_path, default_name=study.name)


def check_study(study: Study) -> None:
    """Check that the nominal sample is a valid run, as far as it can be without running it.

    The scenario with ``set`` applied (and no variable changed) goes through the scenario's,
    the vehicle's, the terrain's and the control section's own validation, so that a bad
    ``set`` stops the study before it starts. A draw that makes a bad file is not checked
    here: that row is an ``invalid`` row of the table.

    Raises:
        ConfigError: naming the scenario's, vehicle's or control section's field the study's
            ``set`` made bad.
    """
    scenario_map, vehicle_map, terrain_map = apply_values(study, {}, None)
    with tempfile.TemporaryDirectory() as tmp:
        files = (vehicle_map, terrain_map)
        scenario = _scenario(study, scenario_map, files, Path(tmp), study.source)
        if scenario.terrain:
            load_terrain(scenario.terrain)
        load_vehicle(scenario.vehicle)
        if scenario.control:
            control_from_mapping(scenario.control, scenario.source)


def _scenario(
    study: Study, scenario_map: dict[str, Any], files: tuple[dict[str, Any], dict[str, Any]],
    folder: Path, source: str,
) -> Scenario:  # fmt: skip
    """The sample's scenario, its vehicle (and changed terrain) written to ``folder``.

    The cores read the vehicle and the terrain from files, as ``scripts/batch.sh`` does.
    """
    _write_files(scenario_map, files, folder, "")
    try:
        return scenario_from_mapping(
            scenario_map, source=study.scenario_path, default_name=study.name
        )
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.problem, exc.value, source=source) from None


def columns(study: Study) -> list[tuple[str, str]]:
    """The table's columns and their dtypes, in order."""
    scenario = nominal_scenario(study)
    out = [("sample", "int64")]
    for v in study.variables:
        out.append((v.path, "bool" if v.boolean else "float64"))
    out += [("scenario_seed", "int64"), ("status", "str"), ("reason", "str")]
    names = metric_names(scenario.control_mode, bool(scenario.terrain))
    out += [(name, "float64") for name in names]
    return out


def _dump(data: Any) -> str:
    """YAML text of a mapping (libyaml's emitter when PyYAML has it: ~10x faster)."""
    text: str = yaml.dump(data, Dumper=_DUMPER, sort_keys=False)
    return text


def run_sample(study: Study, index: int, shared: Path | None = None) -> dict[str, Any]:
    """Row ``index`` of the study: the drawn values, the status, the reason, the figures.

    Args:
        study: the study.
        index: the row.
        shared: a folder for what every row of a chunk reads (the nominal vehicle file),
            written once; None: the row's own temporary folder.
    """
    row, scenario_map, files = _row_start(study, index)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            row |= _run(study, scenario_map, files, Path(tmp), shared)
        except UvError as exc:
            row |= _failure(exc, tmp)
    return row


def _run(
    study: Study, scenario_map: dict[str, Any], files: tuple[dict[str, Any], dict[str, Any]],
    folder: Path, shared: Path | None,
) -> dict[str, Any]:  # fmt: skip
    scenario = _scenario(study, scenario_map, files, folder, "")
    vehicle = parse_vehicle(files[0], source=scenario.vehicle)  # what the file written holds
    terrain = load_terrain(scenario.terrain) if scenario.terrain else None
    if not scenario.control:
        return open_loop_metrics(scenario, run_open_loop(scenario), vehicle, terrain)
    factory = None
    if study.nominal_model:
        nominal = (folder if shared is None else shared) / "nominal_vehicle.yaml"
        if not nominal.is_file():
            _, nominal_map, _ = apply_values(study, {}, None)
            nominal.write_text(_dump(nominal_map), encoding="utf-8")
        factory = nominal_model_factory(scenario.control_mode, str(nominal))
    return closed_loop_metrics(scenario, run_closed_loop(scenario, factory), vehicle, terrain)


def mode_factory(mode: str) -> ControllerFactory:
    """The controller factory ``run_closed_loop`` uses for ``mode`` by default."""
    if mode == "orientation":
        return orientation_controller
    if mode == "position":
        return position_controller
    module: Any = importlib.import_module(EXTERNAL_MODES[mode])
    factory: ControllerFactory = module.make_controller
    return factory


def nominal_model_factory(mode: str, nominal_vehicle: str) -> ControllerFactory:
    """The mode's controller made from ``nominal_vehicle`` (a file) instead of the true one.

    The factories read the vehicle from the scenario's ``vehicle`` and the allocator's
    parameters; both are given the nominal file here, while the world (and the interpreter,
    which allocates on the vehicle itself) keeps the true vehicle.
    """
    default = mode_factory(mode)
    params = load_vehicle(nominal_vehicle)

    def make(scenario: Scenario, spec: Any, allocator: Allocator) -> BodyController:
        return default(replace(scenario, vehicle=nominal_vehicle), spec, Allocator(params))

    return make


def run_chunk(study: Study, indices: Sequence[int]) -> list[dict[str, Any]]:
    """The rows ``indices`` of the study, in order (a Dask task runs one chunk).

    Each row is :func:`run_sample`'s; an open-loop study's rows are stepped side by side
    (:func:`_open_loop_rows`), the same rows faster.
    """
    with tempfile.TemporaryDirectory() as shared:
        if nominal_scenario(study).control:
            rows = [run_sample(study, int(i), Path(shared)) for i in indices]
        else:
            rows = _open_loop_rows(study, [int(i) for i in indices], Path(shared))
    for row in rows:  # a failing row's reason may name the shared folder
        row["reason"] = str(row["reason"]).replace(shared, _TMP)
    return rows


def _open_loop_rows(study: Study, indices: list[int], shared: Path) -> list[dict[str, Any]]:
    """:func:`run_sample` of each row, the open-loop runs stepped together.

    The rows' files are written and read as :func:`run_sample` does; their runs then go
    through :func:`~uv_sim_node.core.batch_many.run_open_loop_many` (each the same trajectory
    as ``run_open_loop``, bit for bit) and are measured as one row's run is. A row whose draw
    gives a closed-loop scenario goes through :func:`run_sample`.
    """
    rows: list[dict[str, Any]] = []
    ready: list[tuple[int, Scenario, VehicleParams, ProfileTerrain | None]] = []
    for index in indices:
        row, scenario_map, files = _row_start(study, index)
        with tempfile.TemporaryDirectory() as tmp:
            try:
                scenario = _scenario(study, scenario_map, files, Path(tmp), "")
                vehicle = parse_vehicle(files[0], source=scenario.vehicle)
                terrain = load_terrain(scenario.terrain) if scenario.terrain else None
            except UvError as exc:
                row |= _failure(exc, tmp)
                scenario = None
        if scenario is not None and scenario.control:
            row = run_sample(study, index, shared)
        elif scenario is not None:
            ready.append((len(rows), scenario, vehicle, terrain))
        rows.append(row)
    # Measured a batch at a time, each of at most MANY_STEPS vehicle-steps (one call of the
    # batched loop), so that a chunk never holds more than ~100 MB of trajectories.
    start = 0
    while start < len(ready):
        end, steps = start, 0
        while end < len(ready) and (end == start or steps + ready[end][1].steps <= MANY_STEPS):
            steps += ready[end][1].steps
            end += 1
        part = ready[start:end]
        runs = run_open_loop_many(
            [r[1] for r in part], vehicles=[r[2] for r in part], terrains=[r[3] for r in part]
        )
        for (at, scenario, vehicle, terrain), run in zip(part, runs, strict=True):
            try:
                if isinstance(run, UvError):
                    raise run
                rows[at] |= open_loop_metrics(scenario, run, vehicle, terrain)
            except UvError as exc:
                rows[at] |= _failure(exc, "")
        start = end
    return rows


def _row_start(
    study: Study, index: int
) -> tuple[dict[str, Any], dict[str, Any], tuple[dict[str, Any], dict[str, Any]]]:
    """Row ``index``'s drawn values and status so far, and its scenario, vehicle and terrain."""
    d = draw(study, index)
    seed = d.scenario_seed
    if seed is None:
        seed = int(study.scenario.get("seed", 0))
    row: dict[str, Any] = {"sample": index, **d.values, "scenario_seed": seed}
    row |= {"status": "ok", "reason": ""}
    scenario_map, vehicle_map, terrain_map = apply_values(study, d.values, d.scenario_seed)
    return row, scenario_map, (vehicle_map, terrain_map)


def _failure(exc: UvError, tmp: str) -> dict[str, str]:
    """A failed row's status and reason (the row's temporary folder named ``<sample>``)."""
    reason = str(exc).replace(tmp, _TMP) if tmp else str(exc)
    if isinstance(exc, ModelError):
        return {"status": "model_failure", "reason": reason}
    if isinstance(exc, ConfigError):
        return {"status": "invalid", "reason": reason}
    return {"status": "error", "reason": reason}


def chunks(indices: Sequence[int], size: int) -> list[list[int]]:
    """``indices`` cut into runs of at most ``size`` (>= 1)."""
    size = max(1, int(size))
    return [list(indices[i : i + size]) for i in range(0, len(indices), size)]


def frame(study: Study, rows: Iterable[dict[str, Any]]) -> pd.DataFrame:
    """Rows as the table's DataFrame: every column, its dtype, missing figures NaN."""
    cols = columns(study)
    data = list(rows)
    df = pd.DataFrame({name: [r.get(name, math.nan) for r in data] for name, _ in cols})
    for name, dtype in cols:
        if dtype == "str":
            df[name] = df[name].astype(object).where(df[name].notna(), "").astype(str)
        else:
            df[name] = df[name].astype(dtype)
    return df


def sample_files(study: Study, index: int, folder: Path) -> tuple[Path, Path]:
    """Write row ``index``'s scenario and vehicle files to ``folder`` (to rerun it with batch).

    Returns:
        (scenario file, vehicle file).
    """
    d = draw(study, index)
    scenario_map, vehicle_map, terrain_map = apply_values(study, d.values, d.scenario_seed)
    folder.mkdir(parents=True, exist_ok=True)
    _write_files(scenario_map, (vehicle_map, terrain_map), folder.resolve(), f"sample_{index}_")
    vehicle_file = Path(scenario_map["vehicle"])
    terrain = scenario_map.get("terrain")
    if isinstance(terrain, str) and terrain and not terrain_map:
        # the scenario moves: a terrain path read beside the original stays beside it
        beside = Path(study.scenario_path).parent / terrain
        if ("/" in terrain or terrain.endswith((".yaml", ".yml"))) and beside.is_file():
            scenario_map["terrain"] = str(beside.resolve())
    scenario_file = folder / f"sample_{index}.yaml"
    scenario_file.write_text(_dump(scenario_map), encoding="utf-8")
    return scenario_file, vehicle_file


def _write_files(
    scenario_map: dict[str, Any], files: tuple[dict[str, Any], dict[str, Any]], folder: Path,
    prefix: str,
) -> None:  # fmt: skip
    """Write the vehicle (and a changed terrain) into ``folder``; point the scenario at them."""
    vehicle_map, terrain_map = files
    vehicle_file = folder / f"{prefix}vehicle.yaml"
    vehicle_file.write_text(_dump(vehicle_map), encoding="utf-8")
    scenario_map["vehicle"] = str(vehicle_file)
    if terrain_map:
        terrain_file = folder / f"{prefix}terrain.yaml"
        terrain_file.write_text(_dump(terrain_map), encoding="utf-8")
        scenario_map["terrain"] = str(terrain_file)


class TableStore:
    """A study's output folder: the parts written so far and the table made from them.

    Args:
        out: the folder (made when missing).
        study: the study; a folder that holds another study's rows is refused.
        version: the project's version, recorded in the table.

    Raises:
        ConfigError: ``out`` holds the rows of a different study file.
    """

    def __init__(self, out: Path, study: Study, version: str) -> None:
        self.out = out
        self.study = study
        self.version = version
        self.parts = out / "parts"
        marker = out / "study.yaml"
        if marker.is_file():
            old = marker.read_text(encoding="utf-8")
            if old != study.text:
                raise ConfigError("--out", "holds the rows of another study file (or an "
                                  "edited one); give a new folder", str(out))  # fmt: skip
        self.parts.mkdir(parents=True, exist_ok=True)
        marker.write_text(study.text, encoding="utf-8")

    def done(self) -> set[int]:
        """The rows already written."""
        out: set[int] = set()
        for part in sorted(self.parts.glob("part-*.parquet")):
            out.update(
                int(i) for i in pq.read_table(part, columns=["sample"])["sample"].to_pylist()
            )
        return out

    def write_part(self, rows: list[dict[str, Any]]) -> None:
        """A finished chunk, atomically (a part is whole or absent)."""
        if not rows:
            return
        first = min(int(r["sample"]) for r in rows)
        path = self.parts / f"part-{first:09d}-{len(rows)}.parquet"
        tmp = path.with_suffix(".tmp")
        frame(self.study, rows).to_parquet(tmp, index=False)
        tmp.replace(path)

    def metadata(self) -> dict[str, str]:
        """What the table records about where it came from."""
        return {
            "project_version": self.version,
            "study_file": self.study.source,
            "study_sha256": self.study.digest,
            "study_text": self.study.text,
            "scenario_file": self.study.scenario_path,
            "rows": str(self.study.rows),
        }

    def table(self, rows: int | None = None) -> pd.DataFrame:
        """The parts' rows below ``rows`` (default the study's), sorted by row, one per row."""
        limit = self.study.rows if rows is None else rows
        parts = [pd.read_parquet(p) for p in sorted(self.parts.glob("part-*.parquet"))]
        if not parts:
            return frame(self.study, [])
        df = pd.concat(parts, ignore_index=True).drop_duplicates("sample")
        df = df[df["sample"] < limit].sort_values("sample", kind="stable")
        return df.reset_index(drop=True)

    def write_table(self, df: pd.DataFrame, *, csv: bool) -> Path:
        """Write ``OUT/table.parquet`` (and ``table.csv``) with the metadata; returns its path."""
        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta[META_KEY] = json.dumps(self.metadata(), sort_keys=True).encode("utf-8")
        path = self.out / "table.parquet"
        pq.write_table(table.replace_schema_metadata(meta), path)
        if csv:
            df.to_csv(self.out / "table.csv", index=False, float_format="%.17g")
            (self.out / "table.meta.json").write_text(
                json.dumps(self.metadata(), indent=2, sort_keys=True) + "\n", encoding="utf-8"
            )
        return path


def table_metadata(path: Path) -> dict[str, str]:
    """The metadata a table records (:meth:`TableStore.metadata`)."""
    meta = pq.read_schema(path).metadata or {}
    if META_KEY not in meta:
        raise ConfigError("table", "is not a study's table (no uv_study metadata)", str(path))
    out: dict[str, str] = json.loads(meta[META_KEY])
    return out


Runner = Callable[[list[list[int]]], Iterator[list[dict[str, Any]]]]
"""Runs chunks of rows and yields each chunk's rows as it finishes, in any order."""


def serial_runner(study: Study) -> Runner:
    """Run the chunks one after the other in this process."""

    def run(parts: list[list[int]]) -> Iterator[list[dict[str, Any]]]:
        for part in parts:
            yield run_chunk(study, part)

    return run


def run_serial(study: Study) -> pd.DataFrame:
    """The whole table, in this process, without a store (for tests and small studies)."""
    return frame(study, run_chunk(study, range(study.rows)))


def run_study(
    store: TableStore,
    runner: Runner,
    *,
    rows: int,
    chunk_size: int,
    progress: Callable[[Progress], None] | None = None,
) -> tuple[pd.DataFrame, Progress]:
    """Run the rows below ``rows`` that ``store`` lacks, writing each chunk as it finishes.

    Returns:
        (the table of rows ``[0, rows)``, the last progress).
    """
    done = {i for i in store.done() if i < rows}
    todo = [i for i in range(rows) if i not in done]
    start = time.perf_counter()
    state = Progress(len(done), rows, 0, 0, 0.0)
    if progress is not None:
        progress(state)
    for part in runner(chunks(todo, chunk_size)):
        store.write_part(part)
        failed = sum(1 for r in part if r["status"] != "ok")
        state = Progress(state.done + len(part), rows, state.ran + len(part),
                         state.failed + failed, time.perf_counter() - start)  # fmt: skip
        if progress is not None:
            progress(state)
    return store.table(rows), state


def steps_per_row(study: Study) -> int:
    """Physics steps of one row (the nominal scenario's)."""
    return nominal_scenario(study).steps
