"""Run a snippet in a fresh interpreter, for tests whose subject is process-wide state (which
numba kernels are compiled, say) that other tests in this process would already have set."""

from __future__ import annotations

import subprocess
import sys


def fresh_python(code: str) -> str:
    """The stripped standard output of ``python -c code`` in a new process (raises if it fails)."""
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.strip()
