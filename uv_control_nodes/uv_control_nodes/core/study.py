"""Study files: an ensemble of batch runs described as data (docs/study_file.md).

A study names a scenario (shipped or a file) and what varies between its samples: any numeric
field of the scenario (its ``current``, ``inputs``, ``graph`` fix noise, ``control`` poles or
``redesign``) or of its vehicle file (``vehicle.`` paths), each as a distribution or a grid.
Fields are named by dotted paths with list indices, ``[*]`` for every element::

    scenario: orientation_step
    samples: 64
    seed: 1
    set: {duration: 15.0}                       # the same change in every sample
    vary:
      vehicle.inertia: {relative: 0.3}          # x U(0.7, 1.3), one factor for the field
      vehicle.thrusters[*].time_constant: {relative: 0.3}
      current.velocity_ned[0]: {uniform: [-0.2, 0.2]}
      graph.position_fix_noise: {normal: [0.3, 0.05]}
      control.poles.wn: {choice: [0.5, 0.7, 0.9]}
      control.redesign: {grid: [true, false]}   # every sample at each value

The study is checked here as far as it can be without running: the fields, the
distributions, that every path reaches a value in the scenario or the vehicle file (or, for an
absolute distribution, a place where one may be written) and that the nominal sample is a valid
scenario (through :func:`~uv_sim_node.core.scenario.scenario_from_mapping`,
:func:`~uv_sim_node.core.vehicle.parse_vehicle` and the control section's own validation:
nothing is validated twice). A drawn sample that is not valid (a normal draw making a time
constant negative) is a failed row of the table, not an error of the study.
"""

from __future__ import annotations

import copy
import hashlib
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from uv_sim_node.core.config import (
    get_int,
    get_mapping,
    get_str,
    load_yaml_mapping,
    reject_unknown,
    to_float,
)
from uv_sim_node.core.errors import MISSING, ConfigError
from uv_sim_node.core.scenario import resolve_scenario_path
from uv_sim_node.core.terrain import terrain_path
from uv_sim_node.core.vehicle import resolve_vehicle_path

__all__ = [
    "MAX_SAMPLES",
    "Kind",
    "Study",
    "Variable",
    "apply_values",
    "load_study",
    "study_from_mapping",
]

STUDY_DIR = Path(__file__).resolve().parent.parent / "data" / "studies"
STUDY_KEYS = (
    "name", "description", "scenario", "samples", "seed", "set", "vary", "seeds",
    "controller_model",
)  # fmt: skip
MAX_SAMPLES = 100_000_000  # rows of one table; a bigger study is split (docs/ensemble.md)
VEHICLE_ROOT = "vehicle"
TERRAIN_ROOT = "terrain"  # ``terrain.points[2][1]``: the scenario's terrain file
_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[(?:\d+|\*)\])*)$")
_INDEX = re.compile(r"\[(\d+|\*)\]")


class Kind(Enum):
    """How a variable is drawn."""

    UNIFORM = "uniform"  # [low, high]
    NORMAL = "normal"  # [mean, standard deviation]
    RELATIVE = "relative"  # +-fraction: the nominal value times U(1 - f, 1 + f)
    CHOICE = "choice"  # one of a list, each equally likely
    GRID = "grid"  # every sample at every value (a full factorial over the grids)


@dataclass(frozen=True)
class Variable:
    """One varied field.

    Args:
        path: the dotted path as written (``vehicle.thrusters[*].time_constant``).
        kind: the distribution.
        params: the distribution's numbers (uniform: low, high; normal: mean, std;
            relative: the fraction) or the values of a choice or grid (numbers or booleans).
    """

    path: str
    kind: Kind
    params: tuple[Any, ...]

    @property
    def boolean(self) -> bool:
        """A choice or grid of booleans (``control.redesign``)."""
        return self.kind in (Kind.CHOICE, Kind.GRID) and isinstance(self.params[0], bool)


@dataclass(frozen=True)
class Study:
    """A validated study.

    Args:
        name: the study's name (file stem unless given).
        source: the file it came from ("" when built in code).
        text: the study file's text (recorded with the table).
        scenario_path: the scenario file, resolved.
        scenario: the scenario file's mapping (as read, before any change).
        vehicle_path: the scenario's vehicle file, resolved.
        vehicle: the vehicle file's mapping (as read).
        terrain_path: the scenario's terrain file when a variable or ``set`` changes it
            (``terrain.`` paths), else "".
        terrain: that terrain file's mapping, else {}.
        samples: draws per grid point (rows = samples x grid points).
        seed: the study's seed; sample ``i`` draws from ``SeedSequence(seed, spawn_key=(i,))``.
        fixed: path -> value set in every sample.
        variables: the varied fields, in the file's order.
        vary_seed: the scenario's ``seed`` (the fix's noise, the turbulence, sensor noise) is
            drawn per sample (``seeds: per_sample``, the default) or kept (``seeds: fixed``).
        nominal_model: the controller is made from the nominal vehicle file (``set`` applied,
            no variable: ``controller_model: nominal``, the default), so that a varied
            ``vehicle.`` field is an error of the controller's model, the report's objective
            4; ``controller_model: true``: the controller is made from the varied vehicle (a
            different vehicle, known exactly; what ``scripts/batch.sh`` runs).
        description: free text.
    """

    name: str
    source: str
    text: str
    scenario_path: str
    scenario: Mapping[str, Any]
    vehicle_path: str
    vehicle: Mapping[str, Any]
    terrain_path: str
    terrain: Mapping[str, Any]
    samples: int
    seed: int
    fixed: Mapping[str, Any]
    variables: tuple[Variable, ...]
    vary_seed: bool = True
    nominal_model: bool = True
    description: str = ""

    @property
    def grid(self) -> tuple[Variable, ...]:
        """The grid variables."""
        return tuple(v for v in self.variables if v.kind is Kind.GRID)

    @property
    def grid_points(self) -> int:
        """Points of the full factorial over the grids (1 without grids)."""
        n = 1
        for v in self.grid:
            n *= len(v.params)
        return n

    @property
    def rows(self) -> int:
        """Rows of the study's table: samples x grid points."""
        return self.samples * self.grid_points

    @property
    def digest(self) -> str:
        """sha256 of the study's text: what a table's rows came from."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()


def shipped_studies() -> list[str]:
    """Names of the studies that ship with the package (``redesign_mdl6``, ...)."""
    return sorted(p.stem for p in STUDY_DIR.glob("*.yaml"))


def load_study(path_text: str | Path) -> Study:
    """Read and validate a study file, or a shipped study by name.

    Raises:
        ConfigError: the first bad field, named with its value and the file.
    """
    path = Path(path_text)
    shipped = STUDY_DIR / f"{path_text}.yaml"
    if not path.is_file() and "/" not in str(path_text) and shipped.is_file():
        path = shipped
    if not path.is_file():
        raise ConfigError("study", f"no such file or shipped study; shipped: "
                          f"{', '.join(shipped_studies())}", str(path_text))  # fmt: skip
    data = load_yaml_mapping(path, what="study file")
    return study_from_mapping(
        data, source=str(path), text=path.read_text(encoding="utf-8"), default_name=path.stem
    )


def study_from_mapping(
    data: Mapping[str, Any], *, source: str = "", text: str = "", default_name: str = "study"
) -> Study:
    """Validate a study given as a mapping (the parsed YAML).

    Raises:
        ConfigError: the first bad field, named with its value.
    """
    reject_unknown(data, STUDY_KEYS, "", source)
    scenario_name = get_str(data, "scenario", "", source)
    scenario_path = _scenario_path(scenario_name, source)
    scenario = load_yaml_mapping(scenario_path, what="scenario")
    vehicle_path = _vehicle_path(scenario, scenario_path, source)
    vehicle = load_yaml_mapping(vehicle_path, what="vehicle file")
    samples = get_int(data, "samples", "", source, default=16, minimum=1)
    if samples > MAX_SAMPLES:
        raise ConfigError("samples", f"must be <= {MAX_SAMPLES}", samples, source=source)
    seed = get_int(data, "seed", "", source, default=0, minimum=0)
    seeds = get_str(
        data, "seeds", "", source, default="per_sample", choices=("per_sample", "fixed")
    )
    model = get_str(data, "controller_model", "", source, default="nominal",
                    choices=("nominal", "true"))  # fmt: skip
    fixed = get_mapping(data, "set", "", source, default={})
    vary = get_mapping(data, "vary", "", source, default={})
    if not vary:
        raise ConfigError("vary", "must name at least one field", vary, source=source)
    for path_key, value in fixed.items():
        _check_path(str(path_key), "set", source)
        if not isinstance(value, (bool, int, float, str, list)):
            raise ConfigError(f"set.{path_key}", "must be a number, a bool, a string or a list",
                              value, source=source)  # fmt: skip
    variables = tuple(_variable(str(k), v, source) for k, v in vary.items())
    terrain_file = ""
    terrain: dict[str, Any] = {}
    if any(_root(str(k)) == TERRAIN_ROOT for k in (*fixed, *vary)):
        terrain_file = str(_terrain_path(scenario, scenario_path, source))
        terrain = load_yaml_mapping(Path(terrain_file), what="terrain file")
    if seeds == "per_sample" and "seed" in vary:
        raise ConfigError("vary.seed", "is drawn per sample; say seeds: fixed to vary it",
                          vary["seed"], source=source)  # fmt: skip
    for key in vary:
        if key in fixed:
            raise ConfigError(f"vary.{key}", "is also in set", vary[key], source=source)
    study = Study(
        name=get_str(data, "name", "", source, default=default_name),
        source=source,
        text=text,
        scenario_path=str(scenario_path),
        scenario=scenario,
        vehicle_path=str(vehicle_path),
        vehicle=vehicle,
        terrain_path=terrain_file,
        terrain=terrain,
        samples=samples,
        seed=seed,
        fixed=dict(fixed),
        variables=variables,
        vary_seed=seeds == "per_sample",
        nominal_model=model == "nominal",
        description=get_str(data, "description", "", source, default=""),
    )
    _check_reachable(study)
    return study


def _scenario_path(name: str, source: str) -> Path:
    """A shipped scenario name, or a path (relative to the study file's folder first)."""
    if source and ("/" in name or name.endswith((".yaml", ".yml"))):
        beside = Path(source).parent / name
        if beside.is_file():
            return beside
    try:
        return resolve_scenario_path(name)
    except ConfigError as exc:
        raise ConfigError("scenario", exc.problem, name, source=source) from None


def _vehicle_path(scenario: Mapping[str, Any], scenario_path: Path, source: str) -> Path:
    """The scenario's vehicle file, a relative path read beside the scenario as it does."""
    name = scenario.get("vehicle")
    if not isinstance(name, str) or not name.strip():
        raise ConfigError("scenario.vehicle", "must name a vehicle", name, source=source)
    if "/" in name or name.endswith((".yaml", ".yml")):
        beside = scenario_path.parent / name
        if not Path(name).is_absolute() and beside.is_file():
            return beside
    try:
        path = resolve_vehicle_path(name)
    except ConfigError as exc:
        raise ConfigError("scenario.vehicle", exc.problem, name, source=source) from None
    if not path.is_file():
        raise ConfigError("scenario.vehicle", "not an existing file", name, source=source)
    return path


def _terrain_path(scenario: Mapping[str, Any], scenario_path: Path, source: str) -> Path:
    """The scenario's terrain file (a relative path read beside the scenario, as it does)."""
    name = scenario.get("terrain")
    if not isinstance(name, str) or not name.strip():
        raise ConfigError("vary", "terrain. paths need a scenario with a terrain", name,
                          source=source)  # fmt: skip
    beside = scenario_path.parent / name
    if ("/" in name or name.endswith((".yaml", ".yml"))) and beside.is_file():
        return beside
    try:
        path = terrain_path(name)
    except ConfigError as exc:
        raise ConfigError("scenario.terrain", exc.problem, name, source=source) from None
    if not path.is_file():
        raise ConfigError("scenario.terrain", "not an existing file", name, source=source)
    return path


def _root(path: str) -> str:
    """Which file a path is in: ``vehicle``, ``terrain`` or "" (the scenario)."""
    head = path.split(".", 1)[0]
    return head if head in (VEHICLE_ROOT, TERRAIN_ROOT) and "." in path else ""


def _variable(path: str, spec: Any, source: str) -> Variable:
    """One entry of ``vary``: ``{kind: params}``."""
    field = f"vary.{path}"
    _check_path(path, "vary", source)
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ConfigError(field, f"must be one of {{{', '.join(k.value for k in Kind)}: ...}}",
                          spec, source=source)  # fmt: skip
    ((key, params),) = spec.items()
    try:
        kind = Kind(key)
    except ValueError:
        raise ConfigError(field, f"unknown distribution; one of {', '.join(k.value for k in Kind)}",
                          key, source=source) from None  # fmt: skip
    f = f"{field}.{kind.value}"
    if kind is Kind.RELATIVE:
        fraction = to_float(params, f, source, minimum=0.0, strict_minimum=True, maximum=1.0)
        if fraction >= 1.0:
            raise ConfigError(
                f, "must be < 1 (a factor 1 - f must stay > 0)", params, source=source
            )
        return Variable(path, kind, (fraction,))
    if not isinstance(params, list) or not params:
        raise ConfigError(f, "must be a non-empty list", params, source=source)
    if kind in (Kind.UNIFORM, Kind.NORMAL):
        if len(params) != 2:
            raise ConfigError(f, "must be [low, high]" if kind is Kind.UNIFORM else
                              "must be [mean, std]", params, source=source)  # fmt: skip
        a = to_float(params[0], f"{f}[0]", source)
        b = to_float(params[1], f"{f}[1]", source)
        if kind is Kind.UNIFORM and not a < b:
            raise ConfigError(f"{f}[1]", f"must be > low ({a:g})", params[1], source=source)
        if kind is Kind.NORMAL and b <= 0.0:
            raise ConfigError(f"{f}[1]", "must be > 0", params[1], source=source)
        return Variable(path, kind, (a, b))
    if all(isinstance(v, bool) for v in params):
        values: tuple[Any, ...] = tuple(params)
    else:
        values = tuple(to_float(v, f"{f}[{i}]", source) for i, v in enumerate(params))
    if len(set(values)) != len(values):
        raise ConfigError(f, "must not repeat a value", params, source=source)
    return Variable(path, kind, values)


def _check_path(path: str, section: str, source: str) -> None:
    """A dotted path of names with ``[i]`` or ``[*]`` indices."""
    parts = path.split(".")
    if not path or any(_SEGMENT.match(p) is None for p in parts):
        raise ConfigError(f"{section}.{path}", "must be a dotted path such as "
                          "control.poles.wn or vehicle.thrusters[*].time_constant",
                          path, source=source)  # fmt: skip
    if parts[0] in (VEHICLE_ROOT, TERRAIN_ROOT) and len(parts) == 1:
        raise ConfigError(f"{section}.{path}", f"names no field of the {parts[0]} file "
                          f"(the scenario's {parts[0]} itself is set under set)", path,
                          source=source)  # fmt: skip


def _tokens(path: str) -> list[str | int | None]:
    """``a.b[2][*].c`` -> ["a", "b", 2, None, "c"] (None: every element)."""
    out: list[str | int | None] = []
    for part in path.split("."):
        m = _SEGMENT.match(part)
        assert m is not None  # checked when the study was read
        out.append(m.group(1))
        out.extend(None if i == "*" else int(i) for i in _INDEX.findall(m.group(2)))
    return out


def _places(root: Any, tokens: Sequence[str | int | None], path: str, create: bool) -> list[Any]:
    """The (container, key) pairs ``tokens`` reach in ``root`` (every element for ``[*]``).

    Raises:
        ConfigError: a step that does not exist (mappings are created on the way when
            ``create``: an absolute value may set a field the file leaves at its default).
    """
    level: list[Any] = [root]
    for depth, token in enumerate(tokens[:-1]):
        nxt: list[Any] = []
        for node in level:
            for key in _keys(node, token, path):
                if isinstance(node, dict) and key not in node:
                    if not create:
                        raise ConfigError(path, "not in the file (give it under set first)",
                                          MISSING)  # fmt: skip
                    node[key] = [] if isinstance(tokens[depth + 1], int) else {}
                nxt.append(node[key])
        level = nxt
    out = [(node, key) for node in level for key in _keys(node, tokens[-1], path)]
    for node, key in out:
        if not create and isinstance(node, dict) and key not in node:
            raise ConfigError(path, "not in the file (give it under set first)", MISSING)
    return out


def _keys(node: Any, token: str | int | None, path: str) -> list[Any]:
    if isinstance(token, str):
        if not isinstance(node, dict):
            raise ConfigError(path, f"{token} is below a value that is not a mapping", node)
        return [token]
    if not isinstance(node, list):
        raise ConfigError(path, "an index below a value that is not a list", node)
    if token is None:
        return list(range(len(node)))
    if token >= len(node):
        raise ConfigError(path, f"index {token} past the list's {len(node)} elements", node)
    return [token]


def _scaled(value: Any, factor: float, path: str) -> Any:
    """``value`` (a number or a nested list of numbers) times ``factor``."""
    if isinstance(value, bool) or value is None:
        raise ConfigError(path, "relative needs a numeric nominal value", value)
    if isinstance(value, (int, float)):
        return float(value) * factor
    if isinstance(value, list):
        return [_scaled(v, factor, path) for v in value]
    raise ConfigError(path, "relative needs a numeric nominal value", value)


def apply_values(
    study: Study, values: Mapping[str, Any], scenario_seed: int | None
) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any]]:
    """The scenario and vehicle mappings of one sample.

    Args:
        study: the study.
        values: path -> the drawn value (the factor for a ``relative`` variable).
        scenario_seed: the scenario's ``seed`` in this sample (None: the file's).

    Returns:
        (scenario mapping, vehicle mapping, terrain mapping), deep copies of the files with
        ``set`` and ``values`` applied (the terrain {} when the study changes none of it).

    Raises:
        ConfigError: a path that does not reach a field.
    """
    scenario = copy.deepcopy(dict(study.scenario))
    vehicle = copy.deepcopy(dict(study.vehicle))
    terrain = copy.deepcopy(dict(study.terrain))
    roots = {"": scenario, VEHICLE_ROOT: vehicle, TERRAIN_ROOT: terrain}
    changes = [(p, v, False) for p, v in study.fixed.items()]
    relative = {v.path for v in study.variables if v.kind is Kind.RELATIVE}
    changes += [(p, v, p in relative) for p, v in values.items()]
    for path, value, is_factor in changes:
        root = _root(path)
        tokens = _tokens(path)[1:] if root else _tokens(path)
        for node, key in _places(roots[root], tokens, path, create=not is_factor):
            if is_factor:
                node[key] = _scaled(node[key], float(value), path)
            else:
                node[key] = copy.deepcopy(value)
    if scenario_seed is not None:
        scenario["seed"] = int(scenario_seed)
    return scenario, vehicle, terrain


def _check_reachable(study: Study) -> None:
    """Every path reaches a field with the nominal values (one factor of 1, low ends, ...)."""
    nominal: dict[str, Any] = {}
    for v in study.variables:
        nominal[v.path] = 1.0 if v.kind is Kind.RELATIVE else v.params[0]
    try:
        apply_values(study, nominal, None)
    except ConfigError as exc:
        root = "vary" if exc.field in nominal else "set"
        raise ConfigError(f"{root}.{exc.field}", exc.problem, exc.value, source=study.source
                          ) from None  # fmt: skip
