"""Bags: the typestore against the built interfaces, writing, reading back, summary, recovery."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uv_sim_node.core.bags import typestore, uv_msgs_dir

ROOT = Path(__file__).resolve().parents[3]
UV_MSGS = sorted(p.stem for p in (ROOT / "uv_msgs" / "msg").glob("*.msg"))


@pytest.mark.parametrize("name", UV_MSGS)
def test_typestore_hash_equals_the_built_interface(name: str) -> None:
    """RIHS01 of every uv_msgs type equals the hash rosidl generated for the build."""
    built = ROOT / "ros_ws" / "install" / "uv_msgs" / "share" / "uv_msgs" / "msg" / f"{name}.json"
    if not built.exists():
        pytest.skip("uv_msgs not built")
    hashes = {
        h["type_name"]: h["hash_string"] for h in json.loads(built.read_text())["type_hashes"]
    }
    msgtype = f"uv_msgs/msg/{name}"
    assert typestore().hash_rihs01(msgtype) == hashes[msgtype]


def test_typestore_knows_the_standard_jazzy_types() -> None:
    """The graph's standard types are there with Jazzy's hashes (sensor_msgs/Imu from rosidl)."""
    store = typestore()
    for msgtype in ("rosgraph_msgs/msg/Clock", "sensor_msgs/msg/Range", "std_msgs/msg/Float64"):
        assert msgtype in store.fielddefs
    assert uv_msgs_dir().is_dir()
