"""Benchmarks printed as ratios (x real time) and latency percentiles; run by scripts/bench.sh.

Not a test: numbers depend on the machine; the README quotes a run on the project's 2-core VM.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# This process's batch runs use OpenBLAS on one thread, as the batch command does
# (uv_control_nodes/tools/batch.py: a threaded expm of a 4x4 costs ~100x more on a busy
# machine, the same bits). Read when numpy and scipy load their OpenBLAS libraries (each its
# own), so both are loaded here; the graph's processes started below get the environment as
# run.sh would.
_BLAS_THREADS = os.environ.get("OPENBLAS_NUM_THREADS")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402, F401  # scipy's own OpenBLAS, loaded now while the variable is set

if _BLAS_THREADS is None:
    del os.environ["OPENBLAS_NUM_THREADS"]

from uv_sim_node.core.allocation import Allocator  # noqa: E402
from uv_sim_node.core.batch import run_open_loop  # noqa: E402
from uv_sim_node.core.current import CurrentModel, CurrentSpec  # noqa: E402
from uv_sim_node.core.disturbance import wrench_schedule_from_rows  # noqa: E402
from uv_sim_node.core.scenario import scenario_from_mapping  # noqa: E402
from uv_sim_node.core.simulation import Simulation  # noqa: E402
from uv_sim_node.core.vehicle import load_vehicle, shipped_vehicles  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / "ros_ws" / "install"
DT = 0.01


def bench_physics(name: str, seconds: float) -> None:
    """RK4 steps per second of the rigid body alone and of the whole simulation step."""
    vehicle = load_vehicle(name)
    state = np.zeros(12)
    state[2] = 10.0
    allocator = Allocator(vehicle)
    tau = np.zeros(6)
    tau[0] = 0.3 * allocator.max_wrench[0]  # a steady surge at 30 % of what the thrusters give
    current = np.array([0.2, 0.0, 0.0])
    sim = Simulation(
        vehicle,
        DT,
        state,
        CurrentModel(CurrentSpec(np.zeros(3))),
        wrench_schedule_from_rows([], "inputs.disturbance", "bench"),
    )
    model = sim.model
    model.step(state, tau, current, DT)  # compile / warm up
    n = 0
    start = time.perf_counter()
    x = state
    while time.perf_counter() - start < seconds:
        for _ in range(1000):
            x = model.step(x, tau, current, DT)
        n += 1000
    rk4 = (time.perf_counter() - start) / n
    out = allocator.allocate(tau)
    sim.command_thrusters(out.thrust, out.angle)
    n = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(1000):
            sim.step()
        n += 1000
    step = (time.perf_counter() - start) / n
    print(
        f"  {name:7s} RK4 step {rk4 * 1e6:6.2f} us ({1 / rk4:9.0f} steps/s)   "
        f"simulation step (thrusters+current+RK4) {step * 1e6:6.2f} us "
        f"({DT / step:7.0f}x real time at dt={DT})"
    )


def bench_batch(name: str) -> None:
    """The open-loop batch runner end to end (allocation, thrusters, RK4, recording)."""
    rows = [[0.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0], [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]]
    scenario = scenario_from_mapping(
        {
            "vehicle": name,
            "duration": 60.0,
            "dt": DT,
            "initial": {"position": [0, 0, 10]},
            "current": {"velocity_ned": [0.2, 0.0, 0.0]},
            "inputs": {"body_wrench": rows},
        },
        source="bench",
    )
    run_open_loop(scenario)  # warm up
    start = time.perf_counter()
    run_open_loop(scenario)
    wall = time.perf_counter() - start
    print(
        f"  {name:7s} batch open loop, {scenario.duration:g} s: {wall * 1e3:7.1f} ms "
        f"= {scenario.duration / wall:6.0f}x real time "
        f"({wall / scenario.steps * 1e6:.2f} us/step)"
    )


def bench_batch_command(repeats: int = 3) -> None:
    """``scripts/batch.sh`` of an 1800 s open-loop RCV-150 run writing its 180,001-row CSV, as
    a whole process (Python's start, the imports, numba's cache, the run, the CSV): the best
    of ``repeats`` wall times, with the CPU seconds of that run (issue 10's goal: >= 1000x)."""
    import yaml  # noqa: PLC0415

    scenario = {
        "vehicle": "rcv150", "duration": 1800.0, "dt": DT,
        "initial": {"position": [0, 0, 10]},
        "inputs": {"body_wrench": [[0.0, 100.0, 0, 0, 0, 0, 0], [5.0, 0, 0, 0, 0, 0, 0]]},
    }  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "open_loop_1800.yaml"
        path.write_text(yaml.safe_dump(scenario))
        args = ["bash", str(ROOT / "scripts" / "batch.sh"), str(path), "--csv", f"{tmp}/run.csv"]
        best = (float("inf"), 0.0)
        for _ in range(repeats):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            subprocess.run(args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            wall = time.perf_counter() - start
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            best = min(best, (wall, cpu))
    wall, cpu = best
    print(
        f"  scripts/batch.sh rcv150 open loop, 1800 s, 180,001-row CSV, whole process: "
        f"{wall:5.2f} s = {1800.0 / wall:5.0f}x real time ({cpu:.2f} s CPU; best of {repeats})"
    )


def bench_closed_loop() -> None:
    """Closed-loop batch runs of the shipped control scenarios (best of 3 each), and one
    controller update."""
    from uv_control_nodes.core.closed_loop import run_closed_loop  # noqa: PLC0415
    from uv_control_nodes.core.measurement import Measurement  # noqa: PLC0415
    from uv_control_nodes.core.orientation import OrientationController  # noqa: PLC0415
    from uv_sim_node.core.scenario import load_scenario, shipped_scenarios  # noqa: PLC0415

    for name in shipped_scenarios():
        scenario = load_scenario(name)
        if not scenario.control:
            continue
        run_closed_loop(scenario)  # warm up
        result = min((run_closed_loop(scenario) for _ in range(3)), key=lambda r: r.wall_time)
        print(
            f"  {name:24s} {scenario.vehicle:7s} {scenario.duration:5.0f} s: "
            f"{result.wall_time * 1e3:7.1f} ms = {result.realtime_factor:5.0f}x real time"
        )
        if scenario.control.get("mode") == "bottom_follow":  # sonars A-D ping every sample
            per = result.wall_time / len(result.sample_t)
            print(f"  {'':24s} {per * 1e3:.2f} ms per sample (update + 4 pings + physics)")
        if scenario.control.get("mode") == "alvin_autopilot":  # two steerable sonars at 2 Hz
            per = result.wall_time / len(result.sample_t)
            switchings = float(result.log["switchings"][-1]) / (scenario.duration / 60.0)
            print(f"  {'':24s} {per * 1e3:.3f} ms per sample; {switchings:.2f} switchings/min")
    for vehicle in ("mdl6", "rcv150"):
        ctl = OrientationController(Allocator(load_vehicle(vehicle)))
        n = 2000
        start = time.perf_counter()
        for k in range(n):
            # A rate that changes every sample: axes with quadratic drag redesign every update
            # (rcv150 yaw); mdl6's damping is linear, so only its orientation gain moves.
            rate = 0.1 + 0.5 * (k % 2)
            ctl.update(
                Measurement(
                    t=k * 0.05,
                    euler=np.array([0.1, 0.2, 0.3]),
                    rates=np.array([rate, rate, rate]),
                    depth=10.0,
                )
            )
        per = (time.perf_counter() - start) / n
        print(
            f"  orientation update, rates alternating, {vehicle:7s}: {per * 1e6:6.1f} us "
            f"({per / 0.05 * 100:.2f} % of a 50 ms sample; {ctl.redesigns} redesigns "
            f"in {n} updates)"
        )


def _percentiles(values: list[float]) -> str:
    a = np.array(values) * 1e3
    return f"p50 {np.percentile(a, 50):6.3f} ms  p99 {np.percentile(a, 99):6.3f} ms  (n={len(a)})"


def bench_graph(samples: int) -> None:
    """Body command on the surface side -> thruster command arriving at the simulator."""
    import rclpy  # noqa: PLC0415  (only this part needs ROS)
    from rclpy.experimental import EventsExecutor  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415

    from uv_msgs.msg import BodyCommand, ThrusterCommand  # noqa: PLC0415

    scenario = ROOT / "tests" / "graph" / "scenarios" / "hold_tether.yaml"
    logs = Path(tempfile.mkdtemp(prefix="uv-bench-"))
    procs = []
    for pkg, exe, extra in (
        ("uv_sim_node", "link", ["-p", "use_sim_time:=true"]),
        ("uv_control_nodes", "thruster_interpreter", ["-p", "use_sim_time:=true"]),
        ("uv_sim_node", "simulator", []),
    ):
        cmd = [
            str(INSTALL / pkg / "lib" / pkg / exe),
            "--ros-args",
            "-p",
            f"scenario:={scenario}",
            *extra,
        ]
        with (logs / f"{exe}.log").open("wb") as log:
            procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
    rclpy.init()
    node = rclpy.create_node("bench")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    sent: dict[int, float] = {}
    hop: dict[int, float] = {}
    chain: dict[int, float] = {}
    node.create_subscription(
        BodyCommand,
        "/surface/body_command",
        lambda m: hop.setdefault(m.seq, time.perf_counter()),
        qos,
    )
    node.create_subscription(
        ThrusterCommand,
        "/vehicle/thruster_command",
        lambda m: chain.setdefault(m.body_seq, time.perf_counter()),
        qos,
    )
    pub = node.create_publisher(BodyCommand, "/surface/body_command", qos)
    ex = EventsExecutor()  # as the graph's nodes: the hop measured is the middleware's
    ex.add_node(node)
    try:
        end = time.monotonic() + 5.0
        while time.monotonic() < end:  # discovery and start-up
            ex.spin_once(timeout_sec=0.05)
        for seq in range(1, samples + 1):
            msg = BodyCommand()
            msg.seq = seq
            msg.wrench.force.x = 100.0 + seq % 7
            sent[seq] = time.perf_counter()
            pub.publish(msg)
            deadline = time.perf_counter() + 0.05
            while time.perf_counter() < deadline and seq not in chain:
                ex.spin_once(timeout_sec=0.005)
            while time.perf_counter() < sent[seq] + 0.02:  # 50 Hz, like a controller
                ex.spin_once(timeout_sec=0.005)
        one_way = [hop[s] - sent[s] for s in sent if s in hop]
        through = [chain[s] - sent[s] for s in sent if s in chain]
        print(f"  one-way DDS hop (same run)          {_percentiles(one_way)}")
        print(
            f"  surface -> link -> interpreter -> simulator's thruster_command "
            f"{_percentiles(through)}"
        )
        print(
            f"  lost: {samples - len(through)} of {samples}; the thrust is then applied at the "
            f"next physics step (<= dt = {DT * 1e3:g} ms of sim time later)"
        )
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in procs:
            p.send_signal(signal.SIGINT)
        for p in procs:
            p.wait(timeout=10)


RESPONDER = """
import sys, rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt64
rclpy.init()
node = rclpy.create_node("bench_responder")
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(UInt64, "/bench/pong", qos)
node.create_subscription(UInt64, "/bench/ping", pub.publish, qos)
ex = EventsExecutor()
ex.add_node(node)
try:
    while rclpy.ok():
        ex.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
"""


def lockstep_floor(round_trips: int) -> float:
    """Empty round trips per second over DDS between two processes (the simulator-controller
    lockstep with nothing to compute): a floor on any synchronous graph's cost."""
    import rclpy  # noqa: PLC0415
    from rclpy.experimental import EventsExecutor  # noqa: PLC0415
    from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415
    from std_msgs.msg import UInt64  # noqa: PLC0415

    responder = subprocess.Popen([sys.executable, "-c", RESPONDER])
    rclpy.init()
    node = rclpy.create_node("bench_lockstep")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got: list[int] = []
    node.create_subscription(UInt64, "/bench/pong", lambda m: got.append(m.data), qos)
    pub = node.create_publisher(UInt64, "/bench/ping", qos)
    ex = EventsExecutor()
    ex.add_node(node)
    try:
        end = time.monotonic() + 20.0
        while time.monotonic() < end and not got:  # discovery, then one answer
            pub.publish(UInt64(data=0))
            ex.spin_once(timeout_sec=0.1)
        start = time.perf_counter()
        for k in range(1, round_trips + 1):
            pub.publish(UInt64(data=k))
            while got[-1] != k:
                ex.spin_once(timeout_sec=0.1)
        return round_trips / (time.perf_counter() - start)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        responder.send_signal(signal.SIGINT)
        responder.wait(timeout=10)


def bench_sync_graph(duration: float, floor: float) -> None:
    """``position_step`` through run.sh's whole graph in sync pacing, the bag recorder on, as
    fast as it goes; next to the lockstep floor of the same run."""
    out = Path(tempfile.mkdtemp(prefix="uv-bench-sync-"))
    args = ["bash", str(ROOT / "scripts" / "run.sh"), "position_step", "--pacing", "sync",
            "--realtime-factor", "0", "--duration", str(duration), "--record", "--out",
            str(out / "run")]  # fmt: skip
    start = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    log = (out / "run" / "logs" / "simulator.log").read_text(errors="replace")
    line = next((x for x in log.splitlines() if "sync rounds" in x), "")
    if proc.returncode != 0 or not line:
        print(f"  sync run failed (exit {proc.returncode}): {proc.stderr[-500:]}")
        return
    words = line.split("; ")[-1].split()
    rounds, speed = int(words[0]), float(words[3].rstrip("x"))
    per_s = rounds / (duration / speed)
    print(
        f"  position_step, {duration:g} s, sync, recorder on: {speed:5.1f}x real time "
        f"({rounds} rounds, {per_s:.0f} rounds/s; run.sh from start to end {wall:.1f} s)"
    )
    print(
        f"  lockstep floor (same run): {floor:.0f} empty round trips/s; a round of this graph "
        f"costs {floor / per_s:.1f} of them"
    )


def bench_ensemble(quick: bool) -> None:
    """Ensemble throughput (docs/ensemble.md) in vehicle-steps/s at dt = 0.01 s, next to one
    batch run of the same scenario in this process.

    Open loop (rows stepped side by side, ``simulation.advance_many``): in this process on one
    of numba's threads and on every core's, and on a LocalCluster of every core (a numba
    thread a worker). Closed loop (one row after the other): in this process and on the
    LocalCluster. The cluster's start is reported apart."""
    import numba  # noqa: PLC0415
    import yaml  # noqa: PLC0415

    from uv_control_nodes.core import ensemble  # noqa: PLC0415
    from uv_control_nodes.core.closed_loop import run_closed_loop  # noqa: PLC0415
    from uv_control_nodes.core.cluster import dask_client, dask_runner  # noqa: PLC0415
    from uv_control_nodes.core.study import load_study  # noqa: PLC0415

    cores = os.cpu_count() or 1
    threads = numba.get_num_threads()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        open_loop = {
            "vehicle": "rcv150", "duration": 300.0, "dt": DT,
            "initial": {"position": [0, 0, 10]}, "current": {"velocity_ned": [0.2, 0.0, 0.0]},
            "inputs": {"body_wrench": [[0.0, 200.0, 0, 0, 0, 0, 0], [30.0, 0, 0, 0, 0, 0, 0]]},
        }  # fmt: skip
        (folder / "open_loop.yaml").write_text(yaml.safe_dump(open_loop))
        studies = {
            "open loop rcv150 300 s": {
                "scenario": "./open_loop.yaml", "samples": 32 if quick else 128, "seed": 1,
                "vary": {"vehicle.drag_quadratic": {"relative": 0.3},
                         "vehicle.mass": {"relative": 0.1}},
            },
            "closed loop position_step 300 s": {
                "scenario": "position_step", "samples": 4 if quick else 8, "seed": 1,
                "vary": {"vehicle.inertia": {"relative": 0.3},
                         "vehicle.drag_quadratic": {"relative": 0.3}},
            },
        }  # fmt: skip
        for label, data in studies.items():
            path = folder / f"{len(label)}.yaml"
            path.write_text(yaml.safe_dump(data))
            study = load_study(path)
            scenario = ensemble.nominal_scenario(study)
            run = run_open_loop if not scenario.control else run_closed_loop
            run(scenario)  # warm up
            single = math.inf
            for _ in range(3):  # the best of 3: the machine is shared
                start = time.perf_counter()
                run(scenario)
                single = min(single, time.perf_counter() - start)
            print(f"  {label}: one batch run {scenario.steps / single:9.3g} steps/s "
                  f"({scenario.duration / single:5.0f}x real time, best of 3)")  # fmt: skip
            ensemble.run_chunk(study, [0])  # warm up (the batched kernel's cache)
            ways = [(1, 0), (threads, 0)] if not scenario.control else [(1, 0)]
            for n_threads, workers in [*ways, (1, cores)]:
                _bench_study(study, scenario.steps, scenario.duration, folder, n_threads,
                             workers, ensemble, dask_client, dask_runner)  # fmt: skip
    numba.set_num_threads(threads)


def _bench_study(
    study: Any, steps_per_row: int, duration: float, folder: Path, n_threads: int, workers: int,
    ensemble: Any, dask_client: Any, dask_runner: Any,
) -> None:  # fmt: skip
    """One line of bench_ensemble: the study in this process on ``n_threads`` of numba's
    threads (``workers`` 0), or on a LocalCluster of ``workers``."""
    import numba  # noqa: PLC0415

    store = ensemble.TableStore(folder / f"out-{study.rows}-{n_threads}-{workers}", study, "b")
    chunk = max(1, min(64, -(-study.rows // (4 * max(1, workers)))))  # the command's default
    start = time.perf_counter()
    if workers == 0:
        numba.set_num_threads(n_threads)
        ensemble.run_study(store, ensemble.serial_runner(study), rows=study.rows,
                           chunk_size=chunk)  # fmt: skip
        begun = end = start
        where = f"in-process, {n_threads} thread{'s' if n_threads > 1 else ' '}"
    else:
        with dask_client(workers) as client:
            begun = time.perf_counter()  # the cluster's start, reported apart
            ensemble.run_study(store, dask_runner(study, client), rows=study.rows,
                               chunk_size=chunk)  # fmt: skip
            end = time.perf_counter()
        where = f"{workers} Dask workers     "
    wall = time.perf_counter() - start
    steps = study.rows * steps_per_row
    extra = ""
    if workers:
        extra = f"; {steps / (end - begun):9.3g} without the cluster's {begun - start:.1f} s start"
    print(f"    ensemble {where} {study.rows:3d} rows: {steps / wall:9.3g} vehicle-steps/s "
          f"({study.rows * duration / wall:6.0f}x real time){extra}")  # fmt: skip


SPANS: dict[str, list[int]] = {}  # the last watched run's log times per topic
VIEW_TOPICS = ("/view/scene", "/view/tf", "/view/terrain", "/sim/state", "/vehicle/imu")


def _view_pid(port: int, timeout: float = 30.0) -> int:
    """The pid of the foxglove_view that run.sh started on ``port`` (read from /proc)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(c.endswith(b"/foxglove_view") for c in cmd) and f"port:={port}".encode() in cmd:
                return int(entry.name)
        time.sleep(0.1)
    raise RuntimeError(f"no foxglove_view on port {port}")


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of a process so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def _watch_view(
    port: int, counts: dict[str, int], window: list[float], spans: dict[str, list[int]]
) -> None:
    """A Foxglove client: subscribe to VIEW_TOPICS, count message frames until the server
    closes (the run's end); ``window`` gets the wall times of the first and last frame,
    ``spans`` the log times (sim ns) per topic; all from the world's start (t > 0)."""
    import json  # noqa: PLC0415

    import websockets  # noqa: PLC0415

    url = f"ws://127.0.0.1:{port}"
    end = time.monotonic() + 30.0
    while True:
        try:
            ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1"])  # type: ignore[list-item]
            break
        except OSError:
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.1)
    topic_of: dict[int, str] = {}
    try:
        async for frame in ws:
            if isinstance(frame, bytes):
                if frame[0] == 1:
                    topic = topic_of[int.from_bytes(frame[1:5], "little")]
                    log_time = int.from_bytes(frame[5:13], "little")
                    if log_time == 0:
                        continue  # the world held at t = 0 until the graph listened
                    counts[topic] = counts.get(topic, 0) + 1
                    spans.setdefault(topic, []).append(log_time)
                    now = time.monotonic()
                    if not window:
                        window.append(now)
                    window[1:] = [now]
                continue
            msg = json.loads(frame)
            if msg.get("op") != "advertise":
                continue
            subs = []
            for ch in msg["channels"]:
                if ch["topic"] in VIEW_TOPICS and ch["topic"] not in topic_of.values():
                    topic_of[len(topic_of) + 1] = ch["topic"]
                    subs.append({"id": len(topic_of), "channelId": ch["id"]})
            if subs:
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
    except websockets.ConnectionClosed:
        pass


def _run_with_view(
    args: list[str], port: int | None, watch: bool
) -> tuple[float, dict[str, int], float, str]:
    """run.sh ARGS --view-port PORT (None: no view); (viewer CPU s per wall s, from its start
    to the run's end, messages per topic, seconds watched, the simulator's final words)."""
    out = Path(tempfile.mkdtemp(prefix="uv-bench-view-"))
    view = [] if port is None else ["--view-port", str(port)]
    cmd = ["bash", str(ROOT / "scripts" / "run.sh"), *args, *view, "--out", str(out / "run")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    counts: dict[str, int] = {}
    window: list[float] = []
    cpu = 0.0
    if port is not None:
        pid = _view_pid(port)
        view_log = out / "run" / "logs" / "foxglove_view.log"
        # Measured from when the node is made (imports and files are start-up, not its cost).
        while proc.poll() is None and "serving ws://" not in _text(view_log):
            time.sleep(0.05)
        cpu0, t0 = _cpu_seconds(pid), time.monotonic()
        cpu1, t1 = cpu0, t0
        if watch:
            asyncio.run(_watch_view(port, counts, window, SPANS))
        while proc.poll() is None:
            try:
                cpu1, t1 = _cpu_seconds(pid), time.monotonic()
            except OSError:
                break
            time.sleep(0.1)
        cpu = (cpu1 - cpu0) / max(t1 - t0, 1e-9)
    proc.wait()
    log = _text(out / "run" / "logs" / "simulator.log")
    line = next((x for x in log.splitlines() if "scenario finished" in x), "(no final line)")
    watched = window[-1] - window[0] if len(window) >= 2 else 0.0
    return cpu, counts, watched, line.split("deg; ")[-1]


def _text(path: Path) -> str:
    try:
        return path.read_text(errors="replace")
    except OSError:
        return ""


def bench_view(duration: float) -> None:
    """foxglove_view (issue 11): with a client at 10x real time, the scene updates and relayed
    messages per second and the viewer's CPU; with none, its CPU; and the world's speed in
    sync with a watched view."""
    port = 8790
    rt = ["default", "--pacing", "realtime", "--realtime-factor", "10", "--duration",
          str(duration)]  # fmt: skip
    SPANS.clear()
    cpu, counts, watched, sim = _run_with_view(rt, port, watch=True)
    rates = ", ".join(f"{t} {n / max(watched, 1e-9):.0f}/s" for t, n in sorted(counts.items()))
    print(f"  default at 10x, realtime, a client on {len(counts)} channels: {rates}; "
          f"viewer CPU {100 * cpu:.0f}% of a core; world: {sim}")  # fmt: skip
    stamps = SPANS.get("/view/tf", [0])
    relayed = SPANS.get("/sim/state", [0])
    made = round((max(stamps) - min(stamps)) * 1e-9 * 50.0) + 1  # /sim/state at 50 Hz
    # A relayed topic starts at its channel's advertisement, up to discovery_period (1 s of
    # wall time) after the topic appeared; its log times are the newest /clock's.
    since = round((max(relayed) - min(relayed)) * 1e-9 * 50.0) + 1
    print(
        f"    transforms at {len(set(stamps))} of the {made} state stamps the world made "
        f"while watched; relayed /sim/state: {len(relayed)} of the ~{since} made since its "
        f"channel was advertised"
    )
    cpu, _counts, _watched, sim = _run_with_view(rt, port + 1, watch=False)
    print(f"  the same with no client: viewer CPU {100 * cpu:.1f}% of a core; world: {sim}")
    sync = ["position_step", "--pacing", "sync", "--realtime-factor", "0", "--duration",
            str(duration)]  # fmt: skip
    cpu, counts, watched, sim = _run_with_view(sync, port + 2, watch=True)
    scene = counts.get("/view/scene", 0) / max(watched, 1e-9)
    print(f"  position_step in sync as fast as it goes, a client watching: {sim}; scene "
          f"{scene:.0f}/s, viewer CPU {100 * cpu:.0f}% of a core")  # fmt: skip
    _cpu, _counts, _watched, sim = _run_with_view(sync, None, watch=False)
    print(f"  the same without the view: {sim}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    parser.add_argument("--ensemble", action="store_true", help="only the ensemble lines")
    parser.add_argument("--view", action="store_true", help="only the Foxglove view's lines")
    args = parser.parse_args()
    if args.view:
        print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
        print("Foxglove view (foxglove_view; docs/foxglove.md):")
        bench_view(30.0 if args.quick else 60.0)
        return 0
    if args.ensemble:
        print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
        print("ensemble (docs/ensemble.md; goals: open loop >= 2e6, closed loop >= 3e5 steps/s):")
        bench_ensemble(args.quick)
        return 0
    seconds = 0.3 if args.quick else 1.0
    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
    print("physics (in-process, numba-compiled RK4):")
    for name in shipped_vehicles():
        bench_physics(name, seconds)
    print("batch (in-process, no DDS):")
    for name in shipped_vehicles():
        bench_batch(name)
    bench_batch_command()
    # The target (tests/uv_control_nodes/core/test_closed_loop.py keeps only a compiled-or-not
    # floor): orientation_step at >= 500x real time on the project's 2-core VM.
    print("closed loop (in-process, no DDS; target >= 500x real time):")
    bench_closed_loop()
    # Issue 10's goals on a 2-core machine: open loop >= 2e6, closed loop >= 3e5 vehicle-steps/s.
    print("ensemble (docs/ensemble.md; goals: open loop >= 2e6, closed loop >= 3e5 steps/s):")
    bench_ensemble(args.quick)
    print("graph latency (tether, 3 processes over Fast DDS on loopback):")
    bench_graph(200 if args.quick else 1000)
    print("synchronous graph (docs/sync.md):")
    floor = lockstep_floor(1000 if args.quick else 3000)
    bench_sync_graph(60.0 if args.quick else 300.0, floor)
    print("Foxglove view (foxglove_view; docs/foxglove.md):")
    bench_view(30.0 if args.quick else 60.0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
