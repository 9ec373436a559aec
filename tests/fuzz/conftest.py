"""Hypothesis profiles of the fuzz tests (issue 14.3).

``ci`` (the default): deterministic (``derandomize``), no example database (nothing is written
into the repository), no deadline (a loaded 2-core machine must not fail a test by its speed);
each test's ``max_examples`` is set by :func:`tests.fuzz.strategies.budget`, sized so that the
whole fuzz suite runs >= 10 000 cases in <= 45 s here. ``deep`` (``HYPOTHESIS_PROFILE=deep``):
20 times as many cases, random, for a local run; no database either.
"""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

_COMMON = {
    "database": None,
    "deadline": None,
    "print_blob": False,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}
settings.register_profile("ci", derandomize=True, **_COMMON)
settings.register_profile("deep", derandomize=False, **_COMMON)

settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
