"""The shared type aliases have one home: ``uv_sim_node.core.types``."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import numpy.typing as npt

from uv_sim_node.core.types import FloatArray

ROOT = Path(__file__).resolve().parents[3]
# A module-level ``FloatArray = ...`` or ``FloatArray: TypeAlias = ...``.
DEFINITION = re.compile(r"^FloatArray\s*(:[^=]*)?=", re.MULTILINE)


def test_float_array_is_float64_ndarray() -> None:
    """The alias is numpy's float64 ndarray type."""
    assert FloatArray == npt.NDArray[np.float64]


def test_float_array_is_defined_once() -> None:
    """No other module of the packages, the tests or the scripts defines its own."""
    homes = [
        str(path.relative_to(ROOT))
        for folder in ("uv_sim_node", "uv_control_nodes", "tests", "scripts")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if DEFINITION.search(path.read_text(encoding="utf-8"))
    ]
    assert homes == ["uv_sim_node/uv_sim_node/core/types.py"]
