"""A study's pictures (PNG, matplotlib's Agg backend): histograms, tornado charts, failures.

- ``hist_<figure>.png``: the figure's histogram over the rows that ran (finite values).
- ``tornado_<figure>.png``: Spearman's rho of the figure with every input, largest first.
- ``failure_region.png``: every row in the two most influential inputs
  (:func:`~uv_control_nodes.core.sensitivity.influential`), failed rows marked.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from uv_control_nodes.core.sensitivity import failed, influential, ran

__all__ = ["write_pictures"]


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def write_pictures(
    df: pd.DataFrame,
    correlations: pd.DataFrame,
    inputs: Sequence[str],
    figures: Sequence[str],
    out: Path,
    title: str,
) -> list[Path]:
    """Write the pictures into ``out``; returns their paths."""
    import matplotlib  # noqa: PLC0415 (only when pictures are made)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    done = ran(df)
    for name in figures:
        values = done[name].astype(float).to_numpy()
        values = values[np.isfinite(values)]
        fig, ax = plt.subplots(figsize=(5, 3.2))
        if values.size:
            ax.hist(values, bins=min(30, max(5, values.size // 5)))
        ax.set(xlabel=name, ylabel="rows", title=f"{title}: {name}")
        fig.tight_layout()
        written.append(out / f"hist_{_safe(name)}.png")
        fig.savefig(written[-1], dpi=90)
        plt.close(fig)
    for name in figures:
        rho = correlations[name].dropna()
        rho = rho.reindex(rho.abs().sort_values().index)
        fig, ax = plt.subplots(figsize=(6, 0.5 * max(2, len(rho)) + 1.2))
        ax.barh(range(len(rho)), rho.to_numpy(), color=["C3" if v < 0 else "C0" for v in rho])
        ax.set_yticks(range(len(rho)), list(rho.index))
        ax.set_xlim(-1, 1)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set(xlabel="Spearman rank correlation", title=f"{title}: {name}")
        fig.tight_layout()
        written.append(out / f"tornado_{_safe(name)}.png")
        fig.savefig(written[-1], dpi=90)
        plt.close(fig)
    pair = influential(df, inputs, figures)
    if len(pair) == 2:
        bad = failed(df).to_numpy()
        x = df[pair[0]].astype(float).to_numpy()
        y = df[pair[1]].astype(float).to_numpy()
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.scatter(x[~bad], y[~bad], s=12, c="C0", label="ran, no contact")
        ax.scatter(x[bad], y[bad], s=24, c="C3", marker="x", label="failed or contact")
        ax.set(xlabel=pair[0], ylabel=pair[1], title=f"{title}: failure region")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        written.append(out / "failure_region.png")
        fig.savefig(written[-1], dpi=90)
        plt.close(fig)
    return written
