"""Bounds on what a run's thrusters spend, shared by the scenario tests (issue 12)."""

from __future__ import annotations

from typing import Any

EFFORT_MARGIN = 1.2  # integrals of |T| and T^2 may grow by 20 %
REVERSAL_MARGIN = (1.25, 0.5)  # x 1.25 + 0.5 a minute
SATURATION_MARGIN = (1.2, 1.0)  # x 1.2 + 1 s


def check_effort(
    summary: dict[str, Any],
    measured: dict[str, tuple[float, float, float, float]],
) -> None:
    """Every measured thruster within its margins (and every named thruster present)."""
    got = {e["name"]: e for e in summary["effort"]}
    for name, (abs_int, sq_int, rev, sat) in measured.items():
        e = got[name]
        where = f"{summary['scenario']} {name}"
        assert e["abs_integral"] <= EFFORT_MARGIN * abs_int + 1.0, (where, e["abs_integral"])
        assert e["square_integral"] <= EFFORT_MARGIN * sq_int + 1.0, (where, e["square_integral"])
        limit = REVERSAL_MARGIN[0] * rev + REVERSAL_MARGIN[1]
        assert e["reversals_per_minute"] <= limit, (where, e["reversals_per_minute"])
        limit = SATURATION_MARGIN[0] * sat + SATURATION_MARGIN[1]
        assert e["saturated_time"] <= limit, (where, e["saturated_time"])
