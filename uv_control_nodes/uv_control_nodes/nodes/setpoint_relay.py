"""The supervisor's set-point relay: calls a controller's ``set_setpoint`` and waits for it.

The supervisor's service ``/surface/supervisor/set_setpoint`` checks a request and then asks
the mode's controller, whose answer (accepted, or the reason it refused) goes back to the
operator. Waiting for that answer inside a service callback needs an executor that runs
coroutines, and rclpy's EventsExecutor, which the graph's nodes run on (a callback costs ~27 us
there against ~1.3 ms on the SingleThreadedExecutor with the supervisor's ~30 entities), does
not. So the clients live on a small node of their own, served by a SingleThreadedExecutor in a
thread of the same process; the supervisor's callback blocks (at most ``timeout``) until that
thread has the answer. The supervisor's core is touched by the main thread only.
"""

from __future__ import annotations

import threading
from typing import Any

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from uv_msgs.srv import SetSetpoint

ANSWER_TIMEOUT = 2.0  # s of wall time for a controller to answer a set point


class SetpointRelay:
    """Clients of the controllers' ``/surface/<mode>/set_setpoint``, on their own thread.

    Args:
        context: the supervisor node's context.
        modes: the mode names to have a client for.
    """

    def __init__(self, context: Any, modes: list[str]) -> None:
        self.node: Node = rclpy.create_node(
            "supervisor_setpoint_relay", context=context, start_parameter_services=False
        )
        self.clients = {
            m: self.node.create_client(SetSetpoint, f"/surface/{m}/set_setpoint") for m in modes
        }
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="setpoint-relay", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and rclpy.ok(context=self.node.context):
                self._executor.spin_once(timeout_sec=0.1)
        except (ExternalShutdownException, RuntimeError):
            pass  # the context was shut down under us: the process is stopping

    def ready(self, mode: str) -> bool:
        """Whether the mode's controller serves its set-point service."""
        return self.clients[mode].service_is_ready()

    def call(self, mode: str, request: Any, timeout: float = ANSWER_TIMEOUT) -> Any | None:
        """The controller's answer, or None if it gave none within ``timeout`` s."""
        answered = threading.Event()
        future = self.clients[mode].call_async(request)
        future.add_done_callback(lambda _f: answered.set())
        if not answered.wait(timeout):
            future.cancel()
            return None
        return future.result()

    def close(self) -> None:
        """Stop the thread and destroy the node (before the context shuts down)."""
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.node.destroy_node()
