"""Hypothesis profiles of the fuzz tests (issue 14.3).

``ci`` (the default): deterministic (``derandomize``), no example database (nothing is written
into the repository), no deadline (a loaded 2-core machine must not fail a test by its speed);
each test's ``max_examples`` is set by :func:`tests.fuzz.strategies.budget`, sized so that the
whole fuzz suite runs >= 10 000 cases in <= 45 s here. ``deep`` (``HYPOTHESIS_PROFILE=deep``):
20 times as many cases, random, for a local run; no database either. Hypothesis's own caches
(the constants it collects from the code, its unicode tables) go to a temporary folder, not to
``.hypothesis/`` in the working directory.
"""

from __future__ import annotations

import os
import tempfile

from hypothesis import HealthCheck, settings
from hypothesis.configuration import set_hypothesis_home_dir

# Set before the test modules are imported: hypothesis collects the code's constants then.
# The folder goes when the session ends.
_HOME = tempfile.TemporaryDirectory(prefix="hypothesis-")
set_hypothesis_home_dir(_HOME.name)

_COMMON = settings(
    database=None,
    deadline=None,
    print_blob=False,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("ci", _COMMON, derandomize=True)
settings.register_profile("deep", _COMMON, derandomize=False)

settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
