"""Terrain classification (report ch. 6.3) and the servo assignment, against hand cases."""

from __future__ import annotations

import math

import pytest

from uv_control_nodes.core.axis_model import DesignError
from uv_control_nodes.core.terrain_class import (
    ClassifierConfig,
    SonarRoles,
    TerrainClassifier,
    TerrainType,
    assignment_for,
    least_reading_type,
)

# Hull-relative readings of a level vehicle 3 m (perpendicular) from a straight bottom of slope
# alpha: the level beam A reads 3 / sin(alpha) ahead, the down beams 3 / cos(alpha).


def _readings(alpha_deg: float, p: float = 3.0) -> dict[str, float | None]:
    a = math.radians(alpha_deg)
    ahead = p / math.sin(a) if a > 0.0 else None
    behind = p / math.sin(-a) if a < 0.0 else None
    down = p / math.cos(a) if abs(alpha_deg) < 90.0 else None
    return {"A": ahead, "B": behind, "C": down, "D": down}


@pytest.mark.parametrize(
    ("alpha", "kind"),
    [(0.0, TerrainType.LEVEL), (30.0, TerrainType.LEVEL), (-44.0, TerrainType.LEVEL),
     (46.0, TerrainType.CLIMB), (75.0, TerrainType.CLIMB), (90.0, TerrainType.CLIMB),
     (-46.0, TerrainType.DROP), (-90.0, TerrainType.DROP)],
)  # fmt: skip
def test_least_reading_is_the_slope_class(alpha: float, kind: TerrainType) -> None:
    """The report's rule classifies a straight bottom by its slope at +-45 deg."""
    assert least_reading_type(_readings(alpha)) is kind


def test_no_echo_is_unknown_and_ties_go_to_level() -> None:
    """Nothing valid: unknown; A and C equal (a 45 deg slope): type 2."""
    assert least_reading_type({"A": None, "B": None, "C": None, "D": None}) is TerrainType.UNKNOWN
    assert least_reading_type({"A": 4.0, "C": 4.0}) is TerrainType.LEVEL
    assert least_reading_type({"A": math.inf, "B": math.nan, "D": 5.0}) is TerrainType.LEVEL


def test_assignment_per_type() -> None:
    """Type 2: vertical holds the distance; types 1 and 3: horizontal holds it (ch. 6.3)."""
    assert assignment_for(TerrainType.LEVEL).distance_axis == "z"
    assert assignment_for(TerrainType.LEVEL).speed_axis == "x"
    for kind in (TerrainType.CLIMB, TerrainType.DROP):
        a = assignment_for(kind)
        assert (a.distance_axis, a.speed_axis) == ("x", "z")
    assert "AA'" in assignment_for(TerrainType.CLIMB).text
    assert "BB'" in assignment_for(TerrainType.DROP).text
    assert "CC'/DD'" in assignment_for(TerrainType.LEVEL).text
    assert [assignment_for(k).code for k in TerrainType] == [0, 1, 2, 3]


def _feed(c: TerrainClassifier, t: float, r: dict[str, float | None]) -> TerrainType:
    for name, value in r.items():
        c.observe(name, t, value)
    return c.update(t)


def test_hysteresis_needs_a_margin_and_confirmation() -> None:
    """A barely smaller A does not switch; a clearly smaller one switches after 3 samples."""
    c = TerrainClassifier(ClassifierConfig(margin_fraction=0.1, margin=0.1, confirm=3))
    assert _feed(c, 0.0, {"A": None, "B": None, "C": 3.0, "D": 3.0}) is TerrainType.LEVEL
    # 2.8 < 3.0 but not below 3.0 * 0.9 - 0.1 = 2.6: stays type 2 however long.
    for k in range(1, 20):
        assert _feed(c, 0.1 * k, {"A": 2.8, "C": 3.0, "D": 3.0}) is TerrainType.LEVEL
    got = [_feed(c, 2.0 + 0.1 * k, {"A": 2.5, "C": 3.0, "D": 3.0}) for k in range(3)]
    assert got == [TerrainType.LEVEL, TerrainType.LEVEL, TerrainType.CLIMB]
    # Back: C must beat A's 2.5 by the margin (2.5 * 0.9 - 0.1 = 2.15).
    for k in range(5):
        assert _feed(c, 3.0 + 0.1 * k, {"A": 2.5, "C": 2.3, "D": 3.0}) is TerrainType.CLIMB


def test_alternating_readings_do_not_chatter() -> None:
    """Readings flipping every sample around equality never change the type."""
    c = TerrainClassifier()
    _feed(c, 0.0, {"A": None, "C": 3.0, "D": 3.0})
    for k in range(1, 40):
        a = 2.5 if k % 2 else 3.5
        assert _feed(c, 0.1 * k, {"A": a, "C": 3.0, "D": 3.0}) is TerrainType.LEVEL


def test_lost_echo_switches_at_once_and_stale_echoes_expire() -> None:
    """The current type's sonar loses its echo: switch at once; pings stop: unknown."""
    c = TerrainClassifier(ClassifierConfig(stale_after=0.5))
    for k in range(5):
        _feed(c, 0.1 * k, {"A": 2.0, "C": 6.0, "D": 6.0})
    assert c.terrain_type is TerrainType.CLIMB
    assert _feed(c, 0.5, {"A": None, "C": 6.0, "D": 6.0}) is TerrainType.LEVEL
    assert c.update(0.9) is TerrainType.LEVEL  # 0.4 s old: still fresh
    assert c.update(1.2) is TerrainType.UNKNOWN  # 0.7 s old: stale
    assert c.ranges(1.2) == {"A": None, "B": None, "C": None, "D": None}


def test_roles_and_config_checks() -> None:
    """Other sonar names work; bad settings and unknown names are refused by name."""
    roles = SonarRoles(forward="fwd", rearward="aft", down=("bow", "stern"))
    assert least_reading_type({"fwd": 1.0, "bow": 2.0}, roles) is TerrainType.CLIMB
    with pytest.raises(DesignError, match="no bottom-following role"):
        roles.type_of("A")
    with pytest.raises(DesignError, match="margin_fraction"):
        ClassifierConfig(margin_fraction=1.0)
    with pytest.raises(DesignError, match="confirm"):
        ClassifierConfig(confirm=0)
    with pytest.raises(DesignError, match="stale_after"):
        ClassifierConfig(stale_after=0.0)
