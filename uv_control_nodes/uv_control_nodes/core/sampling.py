"""Drawing a study's samples: the values of sample ``i``, from its own seed.

Row ``i`` is draw ``d = i // G`` at grid point ``g = i % G`` (``G`` the points of the full
factorial over the grids, the last grid varying fastest). Draw ``d`` takes its values from
``numpy.random.default_rng(SeedSequence(study.seed, spawn_key=(d,)))``, the ``d``-th child of
``SeedSequence(study.seed).spawn`` (numpy's documented way to make independent streams).

So a row depends only on the study and its index, never on how many workers ran the study, in
which order, or how many samples it has (raising ``samples`` appends rows and keeps those
already drawn); and every grid point sees the same draws, the same scenario seed included
(common random numbers: the grid's settings are compared on the same vehicles and the same
noise, a paired comparison).

References:
    NumPy, "Parallel random number generation" (SeedSequence spawning).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from uv_control_nodes.core.study import Kind, Study, Variable
from uv_sim_node.core.errors import ConfigError

__all__ = ["Draw", "draw", "sample_rng"]

SEED_LIMIT = 2**31 - 1  # the scenario seed drawn per sample: a scenario's seed is an integer >= 0


@dataclass(frozen=True)
class Draw:
    """The inputs of one row.

    Args:
        index: the row, from 0.
        draw: the draw, ``index // grid points``.
        point: the grid point, ``index % grid points``.
        values: path -> value, in the study's order (the factor of a ``relative`` variable).
        scenario_seed: the scenario's ``seed`` in this row (None: the file's own).
    """

    index: int
    draw: int
    point: int
    values: dict[str, Any]
    scenario_seed: int | None


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of row ``index`` (see the module docstring)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def draw(study: Study, index: int) -> Draw:
    """The inputs of row ``index`` of ``study``.

    Raises:
        ConfigError: ``index`` outside ``[0, study.rows)``.
    """
    if not 0 <= index < study.rows:
        raise ConfigError("sample", f"must be in [0, {study.rows})", index, source=study.source)
    d, g = divmod(index, study.grid_points)
    rng = sample_rng(study.seed, d)
    point = _grid_point(study, g)
    values: dict[str, Any] = {}
    for v in study.variables:
        # Every variable draws from the stream, grids too (a fixed number of draws per
        # variable), so that adding a grid value does not shift the others' draws.
        values[v.path] = point[v.path] if v.kind is Kind.GRID else _one(v, rng)
        if v.kind is Kind.GRID:
            rng.random()
    seed = int(rng.integers(0, SEED_LIMIT)) if study.vary_seed else None
    return Draw(index=index, draw=d, point=g, values=values, scenario_seed=seed)


def _one(v: Variable, rng: np.random.Generator) -> Any:
    """One draw of a random variable: one uniform or normal number from ``rng``."""
    if v.kind is Kind.UNIFORM:
        return float(rng.uniform(v.params[0], v.params[1]))
    if v.kind is Kind.NORMAL:
        return float(rng.normal(v.params[0], v.params[1]))
    if v.kind is Kind.RELATIVE:
        f = v.params[0]
        return float(rng.uniform(1.0 - f, 1.0 + f))
    # choice: one index, each value equally likely
    return v.params[int(rng.integers(0, len(v.params)))]


def _grid_point(study: Study, point: int) -> dict[str, Any]:
    """The grids' values at full-factorial point ``point`` (the last grid fastest)."""
    grids = study.grid
    if not grids:
        return {}
    combos = itertools.product(*(g.params for g in grids))
    values = next(itertools.islice(combos, point, None))
    return {g.path: value for g, value in zip(grids, values, strict=True)}
