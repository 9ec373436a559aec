"""bag_info: the summary a user reads, its JSON, recovery, and exit codes for bad bags."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uv_sim_node.core.bags import BagWriter, make_qos, typestore
from uv_sim_node.tools.bag_info import main


def _bag(path: Path, n: int = 50) -> None:
    """n /clock messages at 100 Hz of sim time from t = 1 s."""
    store = typestore()
    clock = store.types["rosgraph_msgs/msg/Clock"]
    time = store.types["builtin_interfaces/msg/Time"]
    with BagWriter(path, store=store) as writer:
        writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [make_qos()])
        for k in range(n):
            t_ns = 1_000_000_000 + k * 10_000_000
            msg = clock(time(*divmod(t_ns, 1_000_000_000)))
            writer.write("/clock", store.serialize_cdr(msg, "rosgraph_msgs/msg/Clock"), t_ns)


def test_prints_topics_types_counts_and_sim_time_span(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Exit 0; the lines name the topic, its type and count, and the span 1.00..1.49 s."""
    _bag(tmp_path / "bag")
    assert main([str(tmp_path / "bag")]) == 0
    out = capsys.readouterr().out
    assert "Duration:     0.490 s (sim time)" in out
    assert "Start:        1.000 s" in out
    assert "End:          1.490 s" in out
    assert "Messages:     50" in out
    line = next(x for x in out.splitlines() if "/clock" in x)
    assert line.split()[:3] == ["/clock", "rosgraph_msgs/msg/Clock", "50"]


def test_json_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--json gives the same numbers as data."""
    _bag(tmp_path / "bag", n=11)
    assert main([str(tmp_path / "bag"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["topics"] == [{"name": "/clock", "type": "rosgraph_msgs/msg/Clock", "count": 11}]
    assert data["storage"] == "mcap"
    assert data["duration"] == pytest.approx(0.1)


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda p: None, "no such bag"),
        (lambda p: p.mkdir(), "not a bag"),
        (lambda p: (p.mkdir(), (p / "bag.mcap").write_bytes(b"\x89MCAP0\r\n")), "--recover"),
    ],
)
def test_missing_or_unfinished_bag_is_one_line_and_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make: object, expected: str
) -> None:
    """A bag that cannot be read: exit 1 and one line on stderr saying why, no traceback."""
    path = tmp_path / "bag"
    make(path)  # type: ignore[operator]
    assert main([str(path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("bag_info: error: ")
    assert expected in err


def test_corrupt_bag_is_exit_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A bag whose MCAP file was overwritten with garbage is refused in one line."""
    _bag(tmp_path / "bag")
    (tmp_path / "bag" / "bag.mcap").write_bytes(b"garbage" * 100)
    assert main([str(tmp_path / "bag")]) == 1
    err = capsys.readouterr().err
    assert "not a readable bag" in err
    assert err.count("\n") == 1


def test_recover_rebuilds_a_killed_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--recover OUT writes a closed bag of the complete chunks and prints its summary."""
    _bag(tmp_path / "bag", n=200)
    killed = tmp_path / "killed"
    killed.mkdir()
    (killed / "killed.mcap").write_bytes((tmp_path / "bag" / "bag.mcap").read_bytes())
    assert main([str(killed), "--recover", str(tmp_path / "fixed")]) == 0
    out = capsys.readouterr().out
    assert "recovered 200 messages" in out
    assert "Messages:     200" in out
    assert (tmp_path / "fixed" / "metadata.yaml").exists()
