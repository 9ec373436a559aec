"""BottomMap.clearance (compiled) against its numpy reference, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.fresh_python import fresh_python
from uv_control_nodes.core.bottom_map import BottomMap

HULL = (0.743, 0.565)  # m, the RCV-150's half length and half height


def _same(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    x, y = np.array(a), np.array(b)
    return bool(
        np.array_equal(x, y, equal_nan=True) and np.array_equal(np.signbit(x), np.signbit(y))
    )


def _random_map(rng: np.random.Generator) -> BottomMap:
    m = BottomMap(memory=30.0, window=20.0, gap=float(rng.choice([0.3, 1.5])),
                  extend=float(rng.choice([0.0, 1.0])), spacing=0.0)  # fmt: skip
    for name, down in (("A", False), ("B", False), ("C", True), ("D", True)):
        s, z = rng.uniform(-5.0, 5.0), rng.uniform(5.0, 15.0)
        for i in range(int(rng.integers(0, 14))):
            if rng.random() < 0.1:  # repeated and round points: ties, zero-length segments
                s, z = float(round(s)), float(round(z))
            else:
                s, z = s + rng.normal(0.0, 0.5), z + rng.normal(0.0, 0.5)
            m.add(name, s, z, float(i), down)
    return m


@pytest.mark.parametrize("seed", range(4))
def test_clearance_equals_the_numpy_reference_bit_for_bit(seed: int) -> None:
    """Random outlines (gaps, extensions up and down, ties, touching and entering the hull)."""
    rng = np.random.default_rng(seed)
    for _ in range(1500):
        m = _random_map(rng)
        s, z = (0.0, 10.0) if rng.random() < 0.1 else (rng.uniform(-3, 3), rng.uniform(5, 15))
        assert _same(m.clearance(s, z, *HULL), m.clearance_reference(s, z, *HULL))


def test_clearance_of_a_level_bottom_and_of_no_points() -> None:
    """The test can fail: 3 m below a level bottom's outline, the normal points up (n_z < 0)."""
    m = BottomMap(memory=30.0, window=20.0, gap=1.5, extend=1.0, spacing=0.05)
    assert math.isnan(m.clearance(0.0, 5.0, *HULL)[0])
    for i in range(40):
        m.add("C", -2.0 + 0.1 * i, 10.0, float(i), True)
    c, ns, nz = m.clearance(0.0, 10.0 - 3.0 - HULL[1], *HULL)
    assert c == pytest.approx(3.0, abs=1e-12)
    assert (ns, nz) == (0.0, -1.0)
    assert _same((c, ns, nz), m.clearance_reference(0.0, 10.0 - 3.0 - HULL[1], *HULL))


def test_prune_drops_what_the_rule_drops_and_clearance_follows() -> None:
    """prune keeps exactly the points within memory and window (each track in order), and the
    clearance after it (from the packed points) equals the reference (from the tracks)."""
    rng = np.random.default_rng(7)
    for _ in range(300):
        m = _random_map(rng)
        t, s_now = rng.uniform(0.0, 40.0), rng.uniform(-6.0, 6.0)
        m.memory, m.window = float(rng.uniform(0.0, 14.0)), float(rng.uniform(0.0, 8.0))
        expected = {
            name: [p for p in track if t - p[2] <= m.memory and abs(p[0] - s_now) <= m.window]
            for name, track in m._tracks.items()
        }
        m.prune(t, s_now)
        assert m._tracks == expected
        assert _same(m.clearance(s_now, 10.0, *HULL), m.clearance_reference(s_now, 10.0, *HULL))
        m.add("A", s_now, 9.0, t, False)  # a new point after a prune counts
        assert _same(m.clearance(s_now, 10.0, *HULL), m.clearance_reference(s_now, 10.0, *HULL))


def test_simulation_warm_up_compiles_the_map_kernels_in_a_fresh_process() -> None:
    """setup.sh's warm-up fills numba's cache for the map too (a cold compile is ~3 s, which a
    bottom follower node would otherwise spend at its start)."""
    code = (
        "from uv_sim_node.core import simulation\n"
        "simulation.warm_up()\n"
        "from uv_control_nodes.core import bottom_map\n"
        "print(bool(bottom_map._pieces.signatures), bool(bottom_map._nearest.signatures))\n"
    )
    assert fresh_python(code).endswith("True True")
