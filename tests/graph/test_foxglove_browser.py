"""A real browser reaches foxglove_view: headless Chromium with its own WebSocket.

A small page (served by the test) opens ``ws://127.0.0.1:PORT`` with the ``foxglove.sdk.v1``
subprotocol, subscribes to the scene and to ``/sim/state`` when they are advertised, counts the
binary message frames of each and reports back to the test over HTTP. Chromium runs headless
with a fresh profile and no network beyond this machine. Skips without Chromium
(scripts/setup.sh installs it with apt-get when it can).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, urlparse

import pytest

from tests.graph.foxglove_client import SCENARIO, start_view
from tests.graph.harness import Graph

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

PAGE = """<!doctype html><html><body><script>
const ws = new WebSocket("ws://127.0.0.1:%(port)d", ["foxglove.sdk.v1"]);
ws.binaryType = "arraybuffer";
const wanted = {"/view/scene": 1, "/sim/state": 2};
const counts = {1: 0, 2: 0};
let server = "", last = 0n, done = false;
function report() {
  if (done) return;
  done = true;
  const q = new URLSearchParams({protocol: ws.protocol, server: server, scene: counts[1],
                                 state: counts[2], last: last.toString()});
  fetch("/result?" + q.toString()).finally(() => ws.close());
}
ws.onmessage = (event) => {
  if (typeof event.data === "string") {
    const msg = JSON.parse(event.data);
    if (msg.op === "serverInfo") server = msg.name;
    if (msg.op === "advertise") {
      const subs = msg.channels.filter((c) => c.topic in wanted)
        .map((c) => ({id: wanted[c.topic], channelId: c.id}));
      if (subs.length) ws.send(JSON.stringify({op: "subscribe", subscriptions: subs}));
    }
    return;
  }
  const view = new DataView(event.data);
  if (view.getUint8(0) !== 1) return;  // messageData
  const sub = view.getUint32(1, true);
  counts[sub] = (counts[sub] || 0) + 1;
  if (sub === 2) last = view.getBigUint64(5, true);
  if (counts[1] >= 10 && counts[2] >= 10) report();
};
ws.onerror = () => report();
</script></body></html>
"""


def _serve(page: str, results: list[dict[str, str]]) -> ThreadingHTTPServer:
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            url = urlparse(self.path)
            if url.path == "/result":
                results.append({k: v[0] for k, v in parse_qs(url.query).items()})
                body = b"ok"
            else:
                body = page.encode()
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, format: str, *args: object) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (scripts/setup.sh)")
def test_headless_chromium_receives_the_scene_and_a_plotted_channel(
    graph: Graph, tmp_path: Path
) -> None:
    """The browser negotiates the subprotocol, hears serverInfo, and gets binary message
    frames on the scene and on /sim/state, stamped in sim time."""
    assert CHROMIUM is not None
    graph.start("uv_sim_node", "simulator", f"scenario:={SCENARIO}", "duration:=0.0",
                "realtime_factor:=2.0", sim_time=False)  # fmt: skip
    port = start_view(graph)
    results: list[dict[str, str]] = []
    http = _serve(PAGE % {"port": port}, results)
    profile = tmp_path / "chromium-profile"
    profile.mkdir()
    args = [
        CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={profile}",
        f"http://127.0.0.1:{http.server_address[1]}/",
    ]  # fmt: skip
    with (tmp_path / "chromium.log").open("wb") as log:
        browser = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT,
                                   start_new_session=True)  # fmt: skip
    try:
        end = time.monotonic() + 60.0
        while not results and time.monotonic() < end and browser.poll() is None:
            graph.check_alive()
            time.sleep(0.2)
    finally:
        # Chromium's own processes are in the session it was started in: end that group only.
        if browser.poll() is None:
            os.killpg(browser.pid, signal.SIGTERM)
        try:
            browser.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(browser.pid, signal.SIGKILL)
            browser.wait()
        http.shutdown()
        http.server_close()
    assert results, "no report from the page:\n" + (tmp_path / "chromium.log").read_text()[-2000:]
    (got,) = results
    assert got["protocol"] == "foxglove.sdk.v1"
    assert got["server"] == "uv-sim foxglove_view"
    assert int(got["scene"]) >= 10
    assert int(got["state"]) >= 10
    assert 0 < int(got["last"]) < 600 * 10**9, "sim time (ns), not the wall clock"
