"""The ``joy_evdev`` node: a real joystick or gamepad to sensor_msgs/Joy on ``/joy``.

The ROS ``joy`` package is not available as a wheel here; this reads the Linux evdev device
(``/dev/input/eventN``) itself (:mod:`uv_control_nodes.core.evdev`: ``struct input_event``
parsed with ``struct``, the axes and their ranges from the ``EVIOCGBIT``/``EVIOCGABS``
ioctls), in the axis and button order of the kernel's joydev and the ROS joy package, so the
shipped mappings (``uv_control_nodes/data/joy``) fit.

A Joy goes out at every ``SYN_REPORT`` (a complete frame) and, while nothing changes, every
``1 / autorepeat_rate`` s of wall time, so that a held stick never looks stale to ``teleop``.
The device is polled every ``poll_period`` s of wall time (a steady-clock timer: this node
reads hardware, it does not run on sim time). A device that goes away (unplugged) is logged
and reopened every second; meanwhile no Joy is published and teleop's demand goes to zero.

Parameters:
    device: the event device; "" = the first /dev/input/event* that is a joystick.
    autorepeat_rate: Hz (wall), default 20; 0 = only on change.
    poll_period: s (wall), default 0.01.
    axis_codes, button_codes, axis_range: the layout of a device without the ioctls (a pipe
        or a recording, for tests): EV_ABS and EV_KEY codes and one [min, max] for all axes.
        Default: the Xbox pad's (ABS_X, Y, Z, RX, RY, RZ, HAT0X, HAT0Y; BTN_A ... BTN_THUMBR)
        and [-32768, 32767].

Topics:
    pub /joy (sensor_msgs/Joy; header.stamp: the node's clock, sim time under use_sim_time)
"""

from __future__ import annotations

import errno
import glob
import os
import sys
import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy

from uv_control_nodes.core.evdev import (
    JoyState,
    device_name,
    fixed_layout,
    is_gamepad,
    parse_events,
    read_layout,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.nodes.shell import RELIABLE, declare_float, run_node

XBOX_AXES = [0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x10, 0x11]
XBOX_BUTTONS = [0x130, 0x131, 0x133, 0x134, 0x136, 0x137, 0x13A, 0x13B, 0x13C, 0x13D, 0x13E]


def open_device(path: str) -> int:
    """Open ``path`` for non-blocking reads; a clear ConfigError when it cannot be."""
    try:
        return os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise ConfigError("device", "no such device", path) from None
    except PermissionError:
        raise ConfigError(
            "device",
            "permission denied: add the user to the 'input' group (sudo usermod -aG input "
            "$USER, then log in again) or add a udev rule for the device",
            path,
        ) from None
    except OSError as exc:
        raise ConfigError("device", f"cannot open: {exc.strerror}", path) from None


def find_joystick() -> str:
    """The first /dev/input/event* that is a joystick or gamepad."""
    denied: list[str] = []
    paths = sorted(glob.glob("/dev/input/event*"), key=lambda p: int(p.rsplit("event", 1)[1]))
    for path in paths:
        try:
            fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        except PermissionError:
            denied.append(path)
            continue
        except OSError:
            continue
        try:
            if is_gamepad(read_layout(fd)):
                return path
        except OSError:
            pass
        finally:
            os.close(fd)
    if denied:
        raise ConfigError(
            "device",
            f"no joystick found that may be read ({len(denied)} device(s) denied: add the user to "
            "the 'input' group: sudo usermod -aG input $USER)",
            denied[0],
        )
    where = f"{len(paths)} device(s) checked" if paths else "no /dev/input/event* at all"
    raise ConfigError("device", f"no joystick found ({where}); plug one in or name it", "")


class JoyEvdevNode(Node):
    """Reads the device, publishes Joy."""

    def __init__(self) -> None:
        super().__init__("joy_evdev")
        path = str(self.declare_parameter("device", "").value) or find_joystick()
        rate = declare_float(self, "autorepeat_rate", 20.0, minimum=0.0)
        poll = declare_float(self, "poll_period", 0.01, minimum=0.0, strict=True)
        any_type = ParameterDescriptor(dynamic_typing=True)
        axes = self.declare_parameter("axis_codes", XBOX_AXES, any_type).value
        buttons = self.declare_parameter("button_codes", XBOX_BUTTONS, any_type).value
        span = self.declare_parameter("axis_range", [-32768, 32767], any_type).value
        self.path = path
        self.fd: int | None = open_device(path)
        try:
            self.state: JoyState = read_layout(self.fd)
            how = f"'{device_name(self.fd)}'"
        except OSError:
            # A pipe or a recording: no ioctls; the layout comes from the parameters.
            try:
                lo, hi = (int(v) for v in span)
                self.state = fixed_layout([int(c) for c in axes], [int(c) for c in buttons], lo, hi)
            except (TypeError, ValueError):
                raise ConfigError(
                    "axis_codes/button_codes/axis_range", "must be lists of integers", [axes, span]
                ) from None
            how = "a stream without ioctls (layout from the parameters)"
        self.buffer = b""
        self.repeat = 1.0 / rate if rate > 0.0 else 0.0
        self.last_publish = 0.0
        self.next_reopen = 0.0
        self.pub = self.create_publisher(Joy, "/joy", RELIABLE)
        self.create_timer(poll, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"reading {path}: {how}, {len(self.state.axes)} axes, {len(self.state.buttons)} "
            f"buttons; /joy on every frame and at {rate:g} Hz"
        )

    def _poll(self) -> None:
        now = time.monotonic()
        if self.fd is None:
            if now >= self.next_reopen:
                self._reopen(now)
            return
        frame = False
        try:
            while True:
                chunk = os.read(self.fd, 64 * 24)
                if not chunk:
                    break  # a pipe without a writer, or the end of a file
                events, self.buffer = parse_events(self.buffer + chunk)
                for event in events:
                    frame |= self.state.apply(event)
        except BlockingIOError:
            pass
        except OSError as exc:
            if exc.errno in (errno.ENODEV, errno.EIO):
                self.get_logger().error(f"{self.path} went away ({exc.strerror}); reopening")
                os.close(self.fd)
                self.fd = None
                self.next_reopen = now + 1.0
                return
            raise
        if frame or (self.repeat and now - self.last_publish >= self.repeat):
            self._publish(now)

    def _reopen(self, now: float) -> None:
        self.next_reopen = now + 1.0
        try:
            self.fd = os.open(self.path, os.O_RDONLY | os.O_NONBLOCK)
        except OSError:
            return
        self.get_logger().info(f"{self.path} is back")

    def _publish(self, now: float) -> None:
        axes, buttons = self.state.joy()
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "joy"
        msg.axes = [float(a) for a in axes]
        msg.buttons = [int(b) for b in buttons]
        self.pub.publish(msg)
        self.last_publish = now

    def destroy_node(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Run until stopped."""
    return run_node("joy_evdev", JoyEvdevNode, args=args)


if __name__ == "__main__":
    sys.exit(main())
