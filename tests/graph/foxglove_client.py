"""A Foxglove WebSocket protocol client for the tests, written from the protocol's spec.

https://github.com/foxglove/ws-protocol (docs/spec.md): the client asks for the
``foxglove.sdk.v1`` subprotocol; the server sends ``serverInfo`` and ``advertise`` as JSON
text frames; the client sends ``subscribe`` with its own subscription ids; each message then
arrives as a binary frame: opcode 0x01, uint32 subscription id, uint64 log time (ns), payload
(little endian). Opcode 0x02 is the server's time (uint64 ns).
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import struct
import time
from dataclasses import dataclass, field
from typing import Any

import websockets
from websockets.typing import Subprotocol

from tests.graph.harness import Graph

SUBPROTOCOL = "foxglove.sdk.v1"
SCENARIO = "bottom_follow_slope"  # the RCV-150 over a slope: four fixed sonars, one looking back
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class Received:
    """What a client saw: the server's hello, its channels, and the messages per topic."""

    server_info: dict[str, Any] = field(default_factory=dict)
    subprotocol: str = ""
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)

    def schema(self, topic: str) -> bytes:
        """The channel's schema bytes (base64 for a binary schema encoding, text otherwise)."""
        ch = self.channels[topic]
        if ch.get("schemaEncoding") in ("protobuf", "flatbuffer"):
            return base64.b64decode(ch["schema"])
        return str(ch["schema"]).encode()


async def _watch(url: str, topics: list[str], seconds: float, until: Any) -> Received:
    got = Received()
    async with websockets.connect(
        url, subprotocols=[Subprotocol(SUBPROTOCOL)], max_size=None
    ) as ws:
        got.subprotocol = ws.subprotocol or ""
        subscribed: dict[int, str] = {}
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until(got):
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
            except TimeoutError:
                continue
            except websockets.ConnectionClosed:
                break  # the server stopped (the run's end): what came is what the client saw
            if isinstance(frame, bytes):
                if frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    got.messages.setdefault(subscribed[sub], []).append((log_time, frame[13:]))
                elif frame[0] == TIME:
                    got.times.append(struct.unpack_from("<Q", frame, 1)[0])
                continue
            msg = json.loads(frame)
            if msg.get("op") == "serverInfo":
                got.server_info = msg
            elif msg.get("op") == "advertise":
                wanted = []
                for ch in msg["channels"]:
                    got.channels[ch["topic"]] = ch
                    if ch["topic"] in topics and ch["topic"] not in subscribed.values():
                        sub_id = len(subscribed) + 1
                        subscribed[sub_id] = ch["topic"]
                        wanted.append({"id": sub_id, "channelId": ch["id"]})
                if wanted:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
    return got


def watch(url: str, topics: list[str], seconds: float, until: Any = lambda _got: False) -> Received:
    """Connect, subscribe to ``topics`` as they are advertised, collect for ``seconds`` (wall)
    or until ``until(received)``."""
    return asyncio.run(_watch(url, topics, seconds, until))


def start_view(graph: Graph, *params: str) -> int:
    """Start foxglove_view on a free port; the port it logs."""
    graph.start("uv_sim_node", "foxglove_view", f"scenario:={SCENARIO}", "port:=0", *params,
                sim_time=False)  # fmt: skip
    end = time.monotonic() + 30.0
    while time.monotonic() < end:
        found = re.search(r"serving ws://127\.0\.0\.1:(\d+)", graph.log("foxglove_view"))
        if found:
            return int(found[1])
        graph.check_alive()
        time.sleep(0.1)
    raise AssertionError(
        "foxglove_view did not say where it serves:\n" + graph.log("foxglove_view")
    )
