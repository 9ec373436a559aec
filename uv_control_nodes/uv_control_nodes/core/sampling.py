"""Drawing a study's samples: the values of sample ``i``, from its own seed.

Sample ``i`` draws from ``numpy.random.default_rng(SeedSequence(study.seed, spawn_key=(i,)))``,
which is the ``i``-th child of ``SeedSequence(study.seed).spawn`` (numpy's documented way to
make independent streams): a row depends only on the study and its index, never on how many
workers ran the study, in which order, or how many samples the study has (raising ``samples``
keeps the rows already drawn).

Rows are numbered grid point by grid point: row ``i`` is draw ``i`` at grid point
``i // samples`` (the grids' values in a full factorial, the last grid varying fastest).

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
        values: path -> value, in the study's order (the factor of a ``relative`` variable).
        scenario_seed: the scenario's ``seed`` in this row (None: the file's own).
    """

    index: int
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
    rng = sample_rng(study.seed, index)
    point = _grid_point(study, index // study.samples)
    values: dict[str, Any] = {}
    for v in study.variables:
        # Every variable draws from the stream, grids too (a fixed number of draws per
        # variable), so that adding a grid value does not shift the others' draws.
        values[v.path] = point[v.path] if v.kind is Kind.GRID else _one(v, rng)
        if v.kind is Kind.GRID:
            rng.random()
    seed = int(rng.integers(0, SEED_LIMIT)) if study.vary_seed else None
    return Draw(index=index, values=values, scenario_seed=seed)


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
