"""The message conversions every node uses (nodes/convert.py, core/stamps.py), in-process."""

from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from uv_msgs.msg import BodyCommand
from uv_sim_node.core.stamps import stamp_ns, stamp_s
from uv_sim_node.nodes.convert import body_command, next_seq, ns_to_stamp, wrench_of


@pytest.mark.parametrize("t_ns", [0, 1, 999_999_999, 1_000_000_000, 123_456_789_012])
def test_ns_to_stamp_and_back_is_exact(t_ns: int) -> None:
    """Integer ns survive the round trip through builtin_interfaces/Time exactly."""
    stamp = ns_to_stamp(t_ns)
    assert isinstance(stamp, Time)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert stamp_ns(stamp) == t_ns
    assert stamp_s(stamp) == pytest.approx(t_ns * 1e-9, abs=1e-12)


def test_a_body_command_carries_its_wrench_and_survives_the_wire() -> None:
    """What a source builds is what the supervisor and the interpreter read back, after CDR."""
    wrench = [1.5, -2.0, 3.25, 0.0, -0.125, 7.0]
    cmd = body_command(ns_to_stamp(2_500_000_000), 41, np.array(wrench), "position")
    back = deserialize_message(serialize_message(cmd), BodyCommand)
    np.testing.assert_array_equal(wrench_of(back), wrench)
    assert (back.seq, back.source, back.header.frame_id) == (41, "position", "base_link_frd")
    assert stamp_ns(back.header.stamp) == 2_500_000_000


def test_sequence_numbers_wrap_as_uint32() -> None:
    """seq is a uint32: after 2^32 - 1 comes 0."""
    assert next_seq(0) == 1
    assert next_seq(2**32 - 1) == 0
