"""A table's statistics (core/sensitivity.py) against tables whose answers are known."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from uv_control_nodes.core.sensitivity import (
    by_grid,
    failed,
    influential,
    rank_correlations,
    summary,
)


def _table() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    n = 200
    a, b, c = rng.uniform(0, 1, n), rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    return pd.DataFrame({
        "a": a, "b": b, "c": c, "status": ["ok"] * n,
        "cubic": a**3,                # monotone in a alone
        "falling": -np.exp(b),        # monotone decreasing in b alone
        "contact": (c > 0.8).astype(float),
        "settle": np.where(a > 0.9, np.inf, a),
    })  # fmt: skip


def test_rank_correlation_of_monotone_effects_is_plus_or_minus_one() -> None:
    rho = rank_correlations(_table(), ["a", "b", "c"], ["cubic", "falling", "settle"])
    assert rho.loc["a", "cubic"] == pytest.approx(1.0)
    assert rho.loc["b", "falling"] == pytest.approx(-1.0)
    # inf ranks last (never settled = slowest), the infs tied: by hand, the ranks of a with
    # those above 0.9 replaced by their mean, then Pearson's r of the ranks
    a = _table()["a"].to_numpy()
    ranks = np.argsort(np.argsort(a)).astype(float)
    top = a > 0.9
    tied = ranks.copy()
    tied[top] = ranks[top].mean()
    assert rho.loc["a", "settle"] == pytest.approx(np.corrcoef(ranks, tied)[0, 1], rel=1e-12)
    assert abs(rho.loc["c", "cubic"]) < 0.2  # independent draws


def test_rows_that_did_not_run_are_left_out_and_failures_include_contact() -> None:
    df = _table()
    df.loc[:9, "status"] = "model_failure"
    df.loc[:9, "cubic"] = math.nan
    s = summary(df, ["cubic", "settle"])
    assert s.loc["cubic", "count"] == 190
    assert s.loc["settle", "unsettled"] == np.sum(np.isinf(df["settle"][10:]))
    assert s.loc["cubic", "max"] == df["cubic"][10:].max()
    bad = failed(df)
    assert bad[:10].all()
    assert (bad[10:] == (df["c"][10:] > 0.8)).all()


def test_the_failure_region_is_drawn_in_the_inputs_that_cause_the_failures() -> None:
    assert influential(_table(), ["a", "b", "c"], ["cubic", "falling"])[0] == "c"


def test_per_grid_point_quantiles() -> None:
    df = pd.DataFrame({
        "g": [True] * 5 + [False] * 5, "status": ["ok"] * 9 + ["invalid"],
        "y": [1.0, 2.0, 3.0, 4.0, 5.0, 10.0, 20.0, 30.0, 40.0, math.nan],
    })  # fmt: skip
    q = by_grid(df, ["g"], ["y"])
    assert q.loc[True, ("y", 0.5)] == 3.0
    assert q.loc[False, ("y", 0.5)] == 25.0  # the invalid row is left out
