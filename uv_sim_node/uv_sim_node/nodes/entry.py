"""The graph's executables start here: a stop that comes before the node is even imported ends
the process at once and cleanly.

Importing a node (rclpy, numpy, numba, the scenario) takes ~0.5 s, and seconds on a loaded
machine. A SIGINT in that time (run.sh stopped at once, a Ctrl-C) would raise
KeyboardInterrupt inside an import: a traceback and exit status -2, where a stop is exit 0.
So each console script installs a quiet exit first, then imports its node and runs its
``main`` (nodes/shell.run_node then takes the signals over).
"""

from __future__ import annotations

import importlib
import os
import signal
from collections.abc import Callable


def _quiet(signum: int, frame: object) -> None:
    os._exit(0)  # nothing has started yet: nothing to close


def start(module: str) -> int:
    """Import ``module`` with stops quiet, and run its ``main()``."""
    signal.signal(signal.SIGINT, _quiet)
    signal.signal(signal.SIGTERM, _quiet)
    main: Callable[[], int] = importlib.import_module(module).main
    return main()


def simulator() -> int:
    """``simulator``."""
    return start("uv_sim_node.nodes.simulator")


def link() -> int:
    """``link``."""
    return start("uv_sim_node.nodes.link")


def bag_record() -> int:
    """``bag_record``."""
    return start("uv_sim_node.nodes.bag_recorder")


def bag_play() -> int:
    """``bag_play``."""
    return start("uv_sim_node.nodes.bag_player")


def foxglove_view() -> int:
    """``foxglove_view``."""
    return start("uv_sim_node.nodes.foxglove_view")
