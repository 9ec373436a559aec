"""docs/foxglove_layout.json: every panel is placed, and every path names a real field."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

from uv_sim_node.core.bags import typestore
from uv_sim_node.core.foxglove_view import BASE, MAP, SCENE_TOPIC, TERRAIN_TOPIC, TF_TOPIC

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json"
# The graph's topics the layout plots, with their types (README "The node graph").
TOPIC_TYPES = {
    "/sim/state": "uv_msgs/msg/VehicleState",
    "/vehicle/depth": "uv_msgs/msg/Depth",
    "/vehicle/thruster_command": "uv_msgs/msg/ThrusterCommand",
    "/surface/body_command": "uv_msgs/msg/BodyCommand",
    "/surface/orientation/setpoint": "geometry_msgs/msg/Vector3Stamped",
    "/surface/position/setpoint": "geometry_msgs/msg/PointStamped",
    "/surface/supervisor/status": "uv_msgs/msg/SupervisorStatus",
    "/surface/orientation/status": "uv_msgs/msg/ControllerStatus",
    "/surface/position/status": "uv_msgs/msg/ControllerStatus",
    "/surface/bottom_follow/status": "uv_msgs/msg/BottomFollowStatus",
    "/surface/alvin_autopilot/status": "uv_msgs/msg/AutopilotStatus",
    "/link/status": "uv_msgs/msg/LinkStatus",
    **{f"/vehicle/sonar/{n}": "sensor_msgs/msg/Range" for n in "ABCD"},
    **{f"/vehicle/sonar_ping/{n}": "uv_msgs/msg/SonarPing" for n in ("sweep", "track")},
}


def _layout() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(LAYOUT.read_text())
    return data


def _leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


FIELDDEFS = typestore().fielddefs


def _field_exists(msgtype: str, path: str) -> bool:
    """``a.b[2].c`` names a field of ``msgtype`` (an index only on an array or sequence)."""
    fielddefs = FIELDDEFS
    current = msgtype
    for part in path.split("."):
        name, index = re.fullmatch(r"(\w+)(\[\d+\])?", part).groups()  # type: ignore[union-attr]
        if not current:  # a part after a leaf
            return False
        fields: dict[str, Any] = dict(fielddefs[current][1])
        if name not in fields:
            return False
        entry: Any = fields[name]
        kind, detail = entry
        if index:
            if int(kind) not in (3, 4):  # ARRAY, SEQUENCE
                return False
            kind, detail = detail[0]
        current = detail if int(kind) == 2 else ""  # a message type, or a leaf
    return True


def test_every_panel_is_placed_and_the_two_views_show_the_scene() -> None:
    """The tree places exactly the configured panels; the close-up follows the hull's frame,
    the far view is fixed in map; both show the view's channels."""
    layout = _layout()
    assert sorted(_leaves(layout["layout"])) == sorted(layout["configById"])
    close, far = layout["configById"]["3D!close"], layout["configById"]["3D!far"]
    assert (close["followTf"], close["followMode"]) == (BASE, "follow-position")
    assert (far["followTf"], far["followMode"]) == (MAP, "follow-none")
    for view in (close, far):
        assert set(view["topics"]) == {SCENE_TOPIC, TERRAIN_TOPIC, TF_TOPIC}


def test_every_plotted_path_names_a_field_of_its_topics_type() -> None:
    """Each path is ``<graph topic>.<field path>`` of a field its message type has."""
    paths = [
        p["value"] for panel in _layout()["configById"].values() for p in panel.get("paths", [])
    ]
    assert len(paths) > 30
    for value in paths:
        topic = max((t for t in TOPIC_TYPES if value.startswith(t + ".")), key=len, default="")
        assert topic, f"{value}: not a topic of the graph"
        assert _field_exists(TOPIC_TYPES[topic], value[len(topic) + 1 :]), value


@pytest.mark.parametrize("bad", ["euler[0].x", "nothing", "altitude[1]"])
def test_a_wrong_path_is_caught(bad: str) -> None:
    """The check above can fail."""
    assert not _field_exists("uv_msgs/msg/VehicleState", bad)
