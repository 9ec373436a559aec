"""Type aliases shared by the cores of both packages (the one home of each).

Every module of ``uv_sim_node`` and ``uv_control_nodes`` that annotates a numpy array imports
the alias from here; none defines its own.
"""

from __future__ import annotations

from typing import TypeAlias

import numpy as np
import numpy.typing as npt

FloatArray: TypeAlias = npt.NDArray[np.float64]
"""A float64 array of any shape; each annotated use states its shape, units and frame."""

IntArray: TypeAlias = npt.NDArray[np.int64]
"""An int64 array of any shape (indices, status codes)."""

__all__ = ["FloatArray", "IntArray"]
