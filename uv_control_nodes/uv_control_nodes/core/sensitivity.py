"""What a study's table says: summary statistics, sensitivities, the failure region.

- The summary per figure is pandas' ``describe`` (count, mean, std, min, 5/50/95 %, max) over
  the rows that ran (``status == ok``); NaN figures (not defined for the row) are left out, and
  an infinite settling time (never settled) counts in the percentiles and in ``unsettled``.
- The sensitivity of a figure to an input is Spearman's rank correlation
  (``scipy.stats.spearmanr``) over the rows that ran: monotone effects of any shape count, and
  the rank of an infinite settling time is the largest (a run that never settles is the
  slowest). Booleans are 0/1. An input or figure that does not vary has no correlation (NaN).
- A row fails when it did not run (``status`` not ``ok``) or its hull touched the bottom
  (``contact`` 1). The failure region is drawn in the two inputs that the failure indicator
  correlates with most (in rank), or, without failures, the two inputs that move the figures
  most (largest mean absolute correlation).

References:
    Saltelli et al., Global Sensitivity Analysis: The Primer (2008), ch. 1.2 (rank
    correlation and standardized regression coefficients as screening measures).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["by_grid", "failed", "influential", "rank_correlations", "summary"]


def ran(df: pd.DataFrame) -> pd.DataFrame:
    """The rows whose run finished."""
    return df[df["status"] == "ok"]


def summary(df: pd.DataFrame, figures: Sequence[str]) -> pd.DataFrame:
    """Per figure: ``describe`` of the rows that ran, and how many never settled (inf)."""
    done = ran(df)
    rows = {}
    for name in figures:
        values = done[name].astype(float)
        finite = values[np.isfinite(values)]
        d = finite.describe(percentiles=[0.05, 0.5, 0.95])
        d["unsettled"] = float(np.isinf(values).sum())
        rows[name] = d
    return pd.DataFrame(rows).T


def failed(df: pd.DataFrame) -> pd.Series:
    """True for a row that did not run or whose hull touched the bottom."""
    bad = df["status"] != "ok"
    if "contact" in df:
        bad = bad | (df["contact"] == 1.0)
    return bad


def _rho(x: Any, y: Any) -> float:
    """Spearman's rho of two columns, NaN rows dropped; NaN when either is constant."""
    xa = np.asarray(x, dtype=np.float64)
    ya = np.asarray(y, dtype=np.float64)
    keep = ~(np.isnan(xa) | np.isnan(ya))
    xa, ya = xa[keep], ya[keep]
    if xa.size < 3 or np.all(xa == xa[0]) or np.all(ya == ya[0]):
        return math.nan
    result = stats.spearmanr(xa, ya)
    return float(result.statistic)


def rank_correlations(
    df: pd.DataFrame, inputs: Sequence[str], figures: Sequence[str]
) -> pd.DataFrame:
    """Spearman's rho of every figure (columns) with every input (rows), rows that ran."""
    done = ran(df)
    return pd.DataFrame(
        {f: [_rho(done[i], done[f]) for i in inputs] for f in figures}, index=list(inputs)
    )


def influential(df: pd.DataFrame, inputs: Sequence[str], figures: Sequence[str]) -> list[str]:
    """The two inputs of the failure region (module docstring), most influential first."""
    if len(inputs) <= 2:
        return list(inputs)
    bad = failed(df)
    if bad.any() and not bad.all():
        score = pd.Series({i: abs(_rho(df[i], bad)) for i in inputs})
    else:
        score = rank_correlations(df, inputs, figures).abs().mean(axis=1)
    return list(score.fillna(0.0).sort_values(ascending=False, kind="stable").index[:2])


def by_grid(df: pd.DataFrame, grids: Sequence[str], figures: Sequence[str]) -> pd.DataFrame:
    """Per grid point: the median and the 5 and 95 % points of each figure (rows that ran)."""
    done = ran(df)
    q = done.groupby(list(grids))[list(figures)].quantile([0.05, 0.5, 0.95])
    return q.unstack(level=-1)
