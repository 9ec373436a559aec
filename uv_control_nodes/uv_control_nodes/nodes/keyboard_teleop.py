"""The ``keyboard_teleop`` node: keys in a terminal to sensor_msgs/Joy on ``/joy``.

For people without a joystick: run it in a terminal next to a graph with ``teleop`` (its keys
and their meaning: :mod:`uv_control_nodes.core.keyboard`; ``q`` quits). The terminal is put in
cbreak mode (termios: keys arrive one by one, unechoed; Ctrl-C still stops the node) and
restored on exit. The Joy imitates the ``mapping``'s gamepad, so ``teleop`` needs no other
set-up, and goes out at ``rate`` Hz of wall time (a steady-clock timer: the keyboard is not on
sim time), so the demand never looks stale while the levels are held.

Parameters:
    mapping: the gamepad to imitate (default ``xbox``, the same as ``teleop``'s).
    step: how far one key press moves a demand (default 0.25 of full stick).
    rate: Hz of wall time (default 20).

Topics:
    pub /joy (sensor_msgs/Joy)
"""

from __future__ import annotations

import os
import select
import sys
import termios
import tty

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Joy

from uv_control_nodes.core.keyboard import KeyboardJoy
from uv_control_nodes.core.teleop import load_mapping
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.nodes.shell import RELIABLE, declare_float, run_node, spin

HELP = (
    "keys: w/s surge, z/c sway, r/f heave up/down, a/d yaw, space stop, t set-point mode, "
    "1 manual 2 orientation 3 position 4 bottom_follow 5 alvin_autopilot, q quit"
)


class KeyboardTeleopNode(Node):
    """Reads keys from the terminal, publishes Joy."""

    def __init__(self) -> None:
        super().__init__("keyboard_teleop")
        mapping = load_mapping(str(self.declare_parameter("mapping", "xbox").value))
        step = declare_float(self, "step", 0.25, minimum=0.0, strict=True)
        if step > 1.0:
            raise ConfigError("step", "must be <= 1 (a full stick)", step)
        rate = declare_float(self, "rate", 20.0, minimum=0.0, strict=True)
        self.fd = sys.stdin.fileno()
        if not os.isatty(self.fd):
            raise ConfigError("stdin", "is not a terminal: keyboard_teleop reads keys from one", "")
        self.saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        self.core = KeyboardJoy(mapping, step)
        self.quit = False
        self.pub = self.create_publisher(Joy, "/joy", RELIABLE)
        self.create_timer(1.0 / rate, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(HELP)

    def _tick(self) -> None:
        while select.select([self.fd], [], [], 0.0)[0]:
            key = os.read(self.fd, 1).decode(errors="replace").lower()
            if not key or key == "q":
                self.quit = True
                break
            if self.core.press(key):
                levels = ", ".join(f"{k} {v:+.2f}" for k, v in self.core.levels.items() if v)
                self.get_logger().info(f"{key!r}: {levels or 'all zero'}")
        axes, buttons = self.core.joy()
        msg = Joy()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.axes = [float(a) for a in axes]
        msg.buttons = buttons
        self.pub.publish(msg)

    def destroy_node(self) -> None:
        termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)
        super().destroy_node()


def _run(node: KeyboardTeleopNode) -> None:
    spin(node, done=lambda: node.quit)


def main(args: list[str] | None = None) -> int:
    """Run until q, Ctrl-C or SIGTERM."""
    return run_node("keyboard_teleop", KeyboardTeleopNode, run=_run, args=args)


if __name__ == "__main__":
    sys.exit(main())
