"""Benchmarks printed as ratios (x real time) and latency percentiles; run by scripts/bench.sh.

Not a test: numbers depend on the machine; the README quotes a run on the project's 2-core VM.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from uv_sim_node.core.allocation import Allocator
from uv_sim_node.core.batch import run_open_loop
from uv_sim_node.core.current import CurrentModel, CurrentSpec
from uv_sim_node.core.disturbance import wrench_schedule_from_rows
from uv_sim_node.core.scenario import scenario_from_mapping
from uv_sim_node.core.simulation import Simulation
from uv_sim_node.core.vehicle import load_vehicle, shipped_vehicles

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


def bench_closed_loop() -> None:
    """Closed-loop batch runs of the shipped control scenarios, and one controller update."""
    from uv_control_nodes.core.closed_loop import run_closed_loop  # noqa: PLC0415
    from uv_control_nodes.core.measurement import Measurement  # noqa: PLC0415
    from uv_control_nodes.core.orientation import OrientationController  # noqa: PLC0415
    from uv_sim_node.core.scenario import load_scenario, shipped_scenarios  # noqa: PLC0415

    for name in shipped_scenarios():
        scenario = load_scenario(name)
        if not scenario.control:
            continue
        run_closed_loop(scenario)  # warm up
        result = run_closed_loop(scenario)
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter runs")
    args = parser.parse_args()
    seconds = 0.3 if args.quick else 1.0
    print(f"machine: {os.cpu_count()} cores, python {sys.version.split()[0]}")
    print("physics (in-process, numba-compiled RK4):")
    for name in shipped_vehicles():
        bench_physics(name, seconds)
    print("batch (in-process, no DDS):")
    for name in shipped_vehicles():
        bench_batch(name)
    # The target (tests/uv_control_nodes/core/test_closed_loop.py keeps only a compiled-or-not
    # floor): orientation_step at >= 500x real time on the project's 2-core VM.
    print("closed loop (in-process, no DDS; target >= 500x real time):")
    bench_closed_loop()
    print("graph latency (tether, 3 processes over Fast DDS on loopback):")
    bench_graph(200 if args.quick else 1000)
    print("synchronous graph (docs/sync.md):")
    floor = lockstep_floor(1000 if args.quick else 3000)
    bench_sync_graph(60.0 if args.quick else 300.0, floor)
    return 0


if __name__ == "__main__":
    sys.exit(main())
