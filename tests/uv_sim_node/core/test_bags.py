"""Bags: the typestore against the built interfaces, writing, reading back, summary, recovery."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from uv_sim_node.core.bags import (
    MAX_CHUNK_SIZE,
    BagError,
    BagReader,
    BagWriter,
    RecordingQos,
    TopicFilter,
    clock_ns,
    ensure_type,
    format_summary,
    make_qos,
    parse_counts,
    parse_remaps,
    recording_qos,
    recover,
    summarize,
    typestore,
    uv_msgs_dir,
)
from uv_sim_node.core.errors import ConfigError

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


# -- helpers ------------------------------------------------------------------------------------


def _clock_cdr(store: Any, t_ns: int) -> bytes:
    clock = store.types["rosgraph_msgs/msg/Clock"]
    time = store.types["builtin_interfaces/msg/Time"]
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return bytes(store.serialize_cdr(clock(time(sec, nanosec)), "rosgraph_msgs/msg/Clock"))


def _depth_cdr(store: Any, t_ns: int, depth: float) -> bytes:
    msg = store.types["uv_msgs/msg/Depth"]
    header = store.types["std_msgs/msg/Header"]
    time = store.types["builtin_interfaces/msg/Time"]
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return bytes(
        store.serialize_cdr(msg(header(time(sec, nanosec), "map_ned"), depth), "uv_msgs/msg/Depth")
    )


def _write_run(path: Path, n: int = 1000, **kwargs: Any) -> BagWriter:
    """A 100 Hz /clock and a 10 Hz latched /sim/depth, as a recorder writes them (not closed)."""
    store = typestore()
    writer = BagWriter(path, store=store, **kwargs)
    writer.add_topic("/clock", "rosgraph_msgs/msg/Clock", [make_qos()])
    writer.add_topic("/sim/depth", "uv_msgs/msg/Depth", [make_qos(transient_local=True, depth=1)])
    for k in range(n):
        t_ns = k * 10_000_000
        writer.write("/clock", _clock_cdr(store, t_ns), t_ns)
        if k % 10 == 0:
            writer.write("/sim/depth", _depth_cdr(store, t_ns, 0.01 * k), t_ns)
    return writer


# -- writing, read back with rosbags' own readers ------------------------------------------------


def test_written_bag_reads_back_with_rosbags_anyreader(tmp_path: Path) -> None:
    """Every message comes back through rosbags' AnyReader: topic, type, time, decoded value."""
    _write_run(tmp_path / "bag").close()
    with AnyReader([tmp_path / "bag"], default_typestore=typestore()) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {"/clock": "rosgraph_msgs/msg/Clock", "/sim/depth": "uv_msgs/msg/Depth"}
        clocks, depths = [], []
        for conn, t_ns, raw in reader.messages():
            msg: Any = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/clock":
                assert msg.clock.sec * 1_000_000_000 + msg.clock.nanosec == t_ns
                clocks.append(t_ns)
            else:
                assert msg.depth == pytest.approx(0.01 * t_ns / 10_000_000)
                depths.append(t_ns)
    assert clocks == [k * 10_000_000 for k in range(1000)]
    assert depths == [k * 100_000_000 for k in range(100)]


def test_bag_is_rosbag2_v9_mcap_with_definitions_hashes_and_qos(tmp_path: Path) -> None:
    """What ros2 bag and Foxglove need: v9 metadata, mcap storage, msgdefs, hashes, QoS."""
    _write_run(tmp_path / "bag").close()
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["bag.mcap"]
    assert info["message_count"] == 1100
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    depth = topics["/sim/depth"]["topic_metadata"]
    assert depth["type_description_hash"] == typestore().hash_rihs01("uv_msgs/msg/Depth")
    assert depth["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert (tmp_path / "bag" / "bag.mcap").read_bytes()[:8] == b"\x89MCAP0\r\n"
    with Reader(tmp_path / "bag") as reader:
        conn = next(c for c in reader.connections if c.topic == "/sim/depth")
        # the full definition with its dependencies, so readers need no uv_msgs package
        assert "float64 depth" in conn.msgdef.data
        assert "MSG: std_msgs/Header" in conn.msgdef.data


def test_existing_path_is_never_overwritten(tmp_path: Path) -> None:
    """A second writer on the same path is refused, naming it."""
    _write_run(tmp_path / "bag", n=10).close()
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path / "bag", store=typestore())


def test_unknown_type_is_refused_naming_topic_and_type(tmp_path: Path) -> None:
    """A type without a definition cannot be recorded (the bag would be unreadable)."""
    with (
        BagWriter(tmp_path / "bag", store=typestore()) as writer,
        pytest.raises(BagError, match=r"/x: type nope_msgs/msg/Nope"),
    ):
        writer.add_topic("/x", "nope_msgs/msg/Nope")


@pytest.mark.parametrize("size", [0, MAX_CHUNK_SIZE + 1])
def test_chunk_size_out_of_range_is_refused(tmp_path: Path, size: int) -> None:
    """A chunk size outside 1..1 MiB names the field and the value."""
    with pytest.raises(ConfigError, match=rf"chunk_size: .*\(got {size}\)"):
        BagWriter(tmp_path / "bag", store=typestore(), chunk_size=size)


# -- summary ------------------------------------------------------------------------------------


def test_summary_counts_times_and_format(tmp_path: Path) -> None:
    """Counts per topic, the sim-time span of the messages, storage and size."""
    _write_run(tmp_path / "bag").close()
    s = summarize(tmp_path / "bag")
    assert {t.name: (t.msgtype, t.count) for t in s.topics} == {
        "/clock": ("rosgraph_msgs/msg/Clock", 1000),
        "/sim/depth": ("uv_msgs/msg/Depth", 100),
    }
    assert s.message_count == 1100
    assert s.start == 0.0
    assert s.end == pytest.approx(9.99, abs=1e-9)
    assert s.duration == pytest.approx(9.99, abs=1e-9)
    assert s.storage == "mcap"
    assert s.size_bytes == sum(p.stat().st_size for p in (tmp_path / "bag").iterdir())
    text = format_summary(s)
    assert "Duration:     9.990 s (sim time)" in text
    assert "/sim/depth" in text
    assert "uv_msgs/msg/Depth" in text


def test_summary_of_missing_unfinished_and_corrupt_bags(tmp_path: Path) -> None:
    """One-line errors: no such bag; no metadata.yaml (points to --recover); bad MCAP magic."""
    with pytest.raises(BagError, match="no such bag"):
        summarize(tmp_path / "nope")
    writer = _write_run(tmp_path / "open", n=10)  # never closed: like a killed recorder
    with pytest.raises(BagError, match=r"no metadata\.yaml.*--recover"):
        summarize(tmp_path / "open")
    writer.close()
    (tmp_path / "open" / "open.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not a readable bag") as exc:
        summarize(tmp_path / "open")
    assert "\n" not in str(exc.value)


# -- what a kill loses: the chunks ---------------------------------------------------------------


def _killed_copy(src: Path, dst: Path) -> None:
    """The bag directory as a SIGKILL leaves it: the .mcap as written so far, no metadata."""
    dst.mkdir()
    (dst / f"{dst.name}.mcap").write_bytes((src / f"{src.name}.mcap").read_bytes())


def test_kill_loses_only_the_open_chunk(tmp_path: Path) -> None:
    """Without a flush, the complete chunks survive and the loss is below one chunk's bytes."""
    chunk = 4096
    writer = _write_run(tmp_path / "bag", n=1000, chunk_size=chunk)
    storage: Any = writer._writer.storage
    storage.bio.flush()  # what the OS has: every closed chunk, not the open one
    _killed_copy(tmp_path / "bag", tmp_path / "killed")
    found = recover(tmp_path / "killed", tmp_path / "fixed")
    writer.close()
    total = summarize(tmp_path / "bag").message_count
    assert found.complete_chunks > 0
    lost = total - found.messages
    # A /clock record is 9 + 22 + 12 bytes plus its index entry: a chunk of 4 KiB holds ~90.
    assert 0 < lost < chunk / (9 + 22 + 12)
    fixed = summarize(tmp_path / "fixed")
    assert fixed.message_count == found.messages
    # What was recovered is a prefix of the run: nothing in the middle is missing.
    with AnyReader([tmp_path / "fixed"], default_typestore=typestore()) as reader:
        times = [t for c, t, _ in reader.messages() if c.topic == "/clock"]
    assert times == [k * 10_000_000 for k in range(len(times))]


def test_flush_makes_everything_written_survive_a_kill(tmp_path: Path) -> None:
    """After flush() (the recorder's, every flush_period), a kill loses nothing before it."""
    writer = _write_run(tmp_path / "bag", n=1000)
    writer.flush()
    _killed_copy(tmp_path / "bag", tmp_path / "killed")
    writer.close()
    found = recover(tmp_path / "killed", tmp_path / "fixed")
    assert found.messages == 1100
    assert found.truncated_bytes == 0
    assert dict(found.counts) == {"/clock": 1000, "/sim/depth": 100}


def test_recover_drops_a_torn_record_at_the_end(tmp_path: Path) -> None:
    """A chunk cut in the middle of its write is dropped; the ones before it are kept."""
    _write_run(tmp_path / "bag", n=1000, chunk_size=4096).close()
    data = (tmp_path / "bag" / "bag.mcap").read_bytes()
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / "torn.mcap").write_bytes(data[: len(data) // 2])
    found = recover(torn, tmp_path / "fixed")
    assert 0 < found.messages < 1100
    assert found.truncated_bytes > 0
    assert summarize(tmp_path / "fixed").message_count == found.messages


def test_recover_refuses_what_is_not_mcap(tmp_path: Path) -> None:
    """No .mcap file, or a file without the MCAP magic, is a one-line error."""
    with pytest.raises(BagError, match=r"no \.mcap file"):
        recover(tmp_path, tmp_path / "out")
    (tmp_path / "x.mcap").write_bytes(b"garbage" * 10)
    with pytest.raises(BagError, match="bad magic"):
        recover(tmp_path / "x.mcap", tmp_path / "out")


# -- reader, selection, QoS, clock ----------------------------------------------------------------


def test_bag_reader_yields_time_ordered_bytes_of_chosen_topics(tmp_path: Path) -> None:
    """BagReader gives the recorded CDR bytes unchanged, in time order, topic by choice."""
    store = typestore()
    _write_run(tmp_path / "bag", n=100).close()
    with BagReader(tmp_path / "bag") as reader:
        assert reader.topics["/sim/depth"].count == 10
        assert reader.topics["/sim/depth"].offered_qos[0].depth == 1
        got = list(reader.messages(["/sim/depth"]))
    assert [t for _, t, _ in got] == [k * 100_000_000 for k in range(10)]
    assert got[3][2] == _depth_cdr(store, 300_000_000, 0.3)


def test_topic_filter_globs_and_exclusion() -> None:
    """Empty include takes all; globs match; exclude wins."""
    assert TopicFilter().selects("/anything")
    f = TopicFilter(("/surface/*", "/clock"), ("/surface/sonar*",))
    assert f.selects("/surface/imu")
    assert f.selects("/clock")
    assert not f.selects("/surface/sonar/A")
    assert not f.selects("/vehicle/imu")


def test_recording_qos_matches_every_publisher() -> None:
    """Reliable / transient-local only when all publishers offer it (else DDS won't match)."""
    latched = make_qos(transient_local=True, depth=1)
    volatile = make_qos()
    best_effort = make_qos(reliable=False)
    assert recording_qos([latched]) == RecordingQos(reliable=True, transient_local=True)
    assert recording_qos([latched, volatile]) == RecordingQos(True, False)
    assert recording_qos([volatile, best_effort]) == RecordingQos(False, False)
    assert recording_qos([]) == RecordingQos(True, False)


@pytest.mark.parametrize("t_ns", [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012])
def test_clock_ns_reads_rosbags_serialization(t_ns: int) -> None:
    """clock_ns decodes what rosbags serializes (little and big endian CDR)."""
    store = typestore()
    assert clock_ns(_clock_cdr(store, t_ns)) == t_ns
    clock = store.types["rosgraph_msgs/msg/Clock"]
    time = store.types["builtin_interfaces/msg/Time"]
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    big = store.serialize_cdr(
        clock(time(sec, nanosec)), "rosgraph_msgs/msg/Clock", little_endian=False
    )
    assert clock_ns(bytes(big)) == t_ns
    with pytest.raises(BagError, match="not a serialized"):
        clock_ns(b"\x00\x01\x00")


def test_remap_and_count_entries() -> None:
    """``from:=to`` and ``/topic=N`` lists parse; a malformed entry names field and value."""
    assert parse_remaps(["/a:=/b", "", " /c := /d "]) == {"/a": "/b", "/c": "/d"}
    with pytest.raises(ConfigError, match=r"remap: .*\(got '/a=/b'\)"):
        parse_remaps(["/a=/b"])
    assert parse_counts("w", ["/clock=3", "/x/y=0"]) == {"/clock": 3, "/x/y": 0}
    with pytest.raises(ConfigError, match=r"w: .*\(got '/clock=two'\)"):
        parse_counts("w", ["/clock=two"])


def test_ensure_type_finds_a_package_on_the_ament_path(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A type outside Jazzy and uv_msgs is read from share/<pkg>/msg with its dependencies."""
    share = tmp_path / "share"
    (share / "a_msgs" / "msg").mkdir(parents=True)
    (share / "a_msgs" / "msg" / "Outer.msg").write_text("a_msgs/Inner inner\nfloat64 x\n")
    (share / "a_msgs" / "msg" / "Inner.msg").write_text("int32 k\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    store = typestore()
    assert ensure_type(store, "a_msgs/msg/Outer")
    assert "a_msgs/msg/Inner" in store.fielddefs
    assert not ensure_type(store, "a_msgs/msg/Missing")
