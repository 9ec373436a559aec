"""joy_evdev as a real process, fed input_event records through a FIFO as its device."""

from __future__ import annotations

import errno
import os
import struct
import subprocess
import time
from pathlib import Path

import pytest
from sensor_msgs.msg import Joy

from tests.graph.harness import Graph, executable, next_domain

pytestmark = [pytest.mark.ros]
EV_SYN, EV_KEY, EV_ABS = 0, 1, 3
BTN_A, BTN_TL = 0x130, 0x136


def _event(kind: int, code: int, value: int) -> bytes:
    return struct.pack("qqHHi", 1, 0, kind, code, value)  # the kernel's 64-bit layout


def _open_writer(path: Path, graph: Graph) -> int:
    """The FIFO's write end, once the node has opened its read end."""
    end = time.monotonic() + 15.0
    while time.monotonic() < end:
        try:
            return os.open(path, os.O_WRONLY | os.O_NONBLOCK)
        except OSError as exc:
            if exc.errno != errno.ENXIO:  # ENXIO: no reader yet
                raise
        graph.spin_for(0.05)
    pytest.fail(f"joy_evdev never opened the FIFO:\n{graph.log('joy_evdev')}")


def test_frames_from_a_fifo_become_joy(graph: Graph, tmp_path: Path) -> None:
    """Left stick full up, LB pressed, one SYN_REPORT: one Joy with axis 1 = +1, button 4 = 1;
    nothing more until the autorepeat."""
    fifo = tmp_path / "event0"
    os.mkfifo(fifo)
    joys: list[Joy] = graph.collect(Joy, "/joy")
    graph.start(
        "uv_control_nodes", "joy_evdev", f"device:={fifo}", "autorepeat_rate:=2.0", sim_time=False
    )
    fd = _open_writer(fifo, graph)
    try:
        assert graph.spin_until(lambda: len(joys) > 0, 10.0), graph.log("joy_evdev")  # repeat
        os.write(fd, _event(EV_ABS, 1, -32768) + _event(EV_KEY, BTN_TL, 1))
        graph.spin_for(0.2)
        n = len(joys)
        os.write(fd, _event(EV_SYN, 0, 0))
        assert graph.spin_until(lambda: len(joys) > n and joys[-1].axes[1] == 1.0, 5.0)
        last = joys[-1]
        assert len(last.axes) == 8
        assert len(last.buttons) == 11
        assert list(last.buttons).index(1) == 4  # BTN_TL is LB, the Xbox mapping's deadman
        # Half a record, then the rest: still one clean frame.
        frame = _event(EV_ABS, 3, 32767) + _event(EV_SYN, 0, 0)
        os.write(fd, frame[:10])
        graph.spin_for(0.1)
        os.write(fd, frame[10:])
        assert graph.spin_until(lambda: joys[-1].axes[3] == -1.0, 5.0)
    finally:
        os.close(fd)
    assert "a stream without ioctls" in graph.log("joy_evdev")


@pytest.mark.parametrize(
    ("device", "named"),
    [("/no/such/event0", "device: no such device"), ("", "device: no joystick found")],
)
def test_no_device_is_one_clear_line(device: str, named: str) -> None:
    """No device (or none found): exit 2, one line naming the field."""
    if not device and any(Path("/dev/input").glob("event*")):
        pytest.skip("this machine has input devices")
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    args = ["--ros-args", "-p", f"device:={device}"] if device else []
    proc = subprocess.run(
        [str(executable("uv_control_nodes", "joy_evdev")), *args],
        capture_output=True, text=True, env=env, timeout=30.0, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert named in lines[0], lines[0]
