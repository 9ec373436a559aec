"""The plain logic of scripts/two_hosts.sh: sides, commands, impairments, the schedule."""

from __future__ import annotations

import pytest

from uv_control_nodes.core.graph_plan import plan_graph
from uv_control_nodes.core.two_hosts import (
    Impairments,
    Network,
    Partition,
    fastdds_profile,
    launch_lines,
    parse_partition,
    partition_active,
    side_of,
    sim_time_of_progress,
    split_plan,
)
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import load_scenario


def test_the_plan_splits_into_vehicle_surface_and_world() -> None:
    """Every node of run.sh's closed-loop plan lands on its side, in the plan's order."""
    plan = plan_graph(load_scenario("yaw_step"), bag="/tmp/b")
    sides = {k: [n.executable for n in v] for k, v in split_plan(plan).items()}
    assert sides == {
        "vehicle": ["link", "thruster_interpreter"],
        "surface": ["supervisor", "teleop", "orientation_controller"],
        "world": ["bag_record", "simulator"],
    }
    lines = launch_lines(plan, Network(prefix="uvx"))
    assert [line[0] for line in lines] == ["uvx-vehicle", "uvx-vehicle", "uvx-surface",
                                          "uvx-surface", "uvx-surface", "uvx-world",
                                          "uvx-world"]  # fmt: skip
    assert lines[-1][2] == "simulator"
    assert lines[-1][3] == "--ros-args"


def test_open_loop_command_player_is_the_surface() -> None:
    """The command player (the manual source of an open-loop run) is the surface's."""
    assert side_of("command_player") == "surface"
    assert side_of("foxglove_view") == "world"


def test_network_commands_make_and_remove_what_they_name() -> None:
    """The addresses, the veths into the world's bridge, the multicast route; down deletes
    every namespace up made."""
    net = Network(prefix="uvx", subnet="10.9.8")
    up = [" ".join(c) for c in net.up()]
    made = {c.split()[-1] for c in up if c.startswith("ip netns add")}
    assert made == {"uvx-vehicle", "uvx-surface", "uvx-world"}
    assert "ip -n uvx-vehicle addr add 10.9.8.1/24 dev tether0" in up
    assert "ip -n uvx-surface addr add 10.9.8.2/24 dev tether0" in up
    assert "ip -n uvx-world addr add 10.9.8.3/24 dev br0" in up
    assert "ip -n uvx-surface route add 224.0.0.0/4 dev tether0" in up
    assert any("veth peer name to-vehicle netns uvx-world" in c for c in up)
    removed = {c[-1] for c in net.down()}
    assert removed == made


def test_loss_rate_and_netem_commands() -> None:
    """Loss drops the other side's UDP in each side's input hook; the rate is an HTB class
    for packets to the other side; netem only when the kernel has it."""
    net = Network(prefix="uvx")
    imp = Impairments(loss=20.0, rate_kbit=64.0, delay_ms=100.0, jitter_ms=10.0)
    cmds = [" ".join(c) for c in net.impair(imp, netem=False)]
    assert ("ip netns exec uvx-surface nft add rule inet uv_tether input ip saddr 10.77.0.1 "
            "meta l4proto udp numgen random mod 100 < 20 drop") in cmds  # fmt: skip
    assert ("ip netns exec uvx-vehicle nft add rule inet uv_tether input ip saddr 10.77.0.2 "
            "meta l4proto udp numgen random mod 100 < 20 drop") in cmds  # fmt: skip
    assert any("classid 1:10 htb rate 64kbit ceil 64kbit" in c for c in cmds)
    assert any("u32 match ip dst 10.77.0.1/32 flowid 1:10" in c for c in cmds)
    assert not any("netem" in c for c in cmds)
    with_netem = [" ".join(c) for c in net.impair(imp, netem=True)]
    assert sum("netem delay 100ms 10ms" in c for c in with_netem) == 2
    assert net.impair(Impairments(), netem=True) == []
    # netem alone still needs the HTB class to hang under (at a rate that does not limit).
    alone = [" ".join(c) for c in net.impair(Impairments(delay_ms=5.0), netem=True)]
    assert any("rate 10gbit" in c for c in alone)
    assert any("netem delay 5ms" in c for c in alone)
    # Taken off again: the loss's table and the rate's root qdisc, on both sides.
    off = [" ".join(c) for c in net.unimpair()]
    assert off == [
        "ip netns exec uvx-vehicle nft delete table inet uv_tether",
        "ip netns exec uvx-vehicle tc qdisc del dev tether0 root",
        "ip netns exec uvx-surface nft delete table inet uv_tether",
        "ip netns exec uvx-surface tc qdisc del dev tether0 root",
    ]


def test_partition_commands_cut_both_ways_and_heal() -> None:
    """A cut drops everything from the other side on both sides; healing deletes the table."""
    net = Network()
    cut = [" ".join(c) for c in net.partition(True)]
    assert "ip netns exec uv-vehicle nft add rule inet uv_partition input ip saddr 10.77.0.2 drop" \
        in cut  # fmt: skip
    assert "ip netns exec uv-surface nft add rule inet uv_partition input ip saddr 10.77.0.1 drop" \
        in cut  # fmt: skip
    heal = [" ".join(c) for c in net.partition(False)]
    assert heal == [f"ip netns exec uv-{s} nft delete table inet uv_partition"
                    for s in ("vehicle", "surface")]  # fmt: skip


def test_partition_schedule_in_sim_time() -> None:
    """Cut from START (inclusive) to START + SECONDS (exclusive)."""
    p = parse_partition("3:2.5")
    assert p == Partition(3.0, 2.5)
    assert p.end == 5.5
    assert [partition_active(p, t) for t in (2.99, 3.0, 5.49, 5.5)] == [False, True, True, False]
    assert not partition_active(None, 4.0)
    for bad in ("3", "a:1", "-1:2", "1:0", "1:2:3", "1:inf"):
        with pytest.raises(ConfigError, match="--partition"):
            parse_partition(bad)


def test_impairments_are_checked_and_described() -> None:
    """Bad values name their option; the description is one line."""
    for kwargs, option in (({"loss": 101.0}, "--loss"), ({"loss": -1.0}, "--loss"),
                           ({"rate_kbit": 0.0}, "--rate"), ({"jitter_ms": 5.0}, "--jitter"),
                           ({"delay_ms": float("nan")}, "--delay")):  # fmt: skip
        with pytest.raises(ConfigError, match=option):
            Impairments(**kwargs)  # type: ignore[arg-type]
    assert Impairments().describe() == "none"
    text = Impairments(loss=5, rate_kbit=100, partition=Partition(1, 2)).describe()
    assert text == "loss 5% of UDP each way, rate 100 kbit/s each way, partition 1-3 s of sim time"


def test_bad_names_are_refused() -> None:
    """A prefix becomes a namespace name; a subnet three octets."""
    for prefix in ("", "UV", "a" * 11, "9uv", "uv_x"):
        with pytest.raises(ConfigError, match="--netns-prefix"):
            Network(prefix=prefix)
    for subnet in ("10.77", "10.77.0.1", "10.300.0", "a.b.c"):
        with pytest.raises(ConfigError, match="--subnet"):
            Network(subnet=subnet)


def test_progress_file_sim_time() -> None:
    """The simulator's progress line gives the sim time; nothing yet gives None."""
    line = "0.3100\tt=    3.1/10.0 s ( 31%)     1.0x real time  realtime  mode manual\n"
    assert sim_time_of_progress(line) == pytest.approx(3.1)
    assert sim_time_of_progress("") is None
    assert sim_time_of_progress("0.1\t") is None


def test_fastdds_profile_is_the_side_address_only() -> None:
    """UDPv4 on the side's address, no builtin transports (no shared memory)."""
    xml = fastdds_profile(Network(subnet="10.1.2"), "surface")
    assert "<address>10.1.2.2</address>" in xml
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in xml
    assert 'is_default_profile="true"' in xml
    # Lost samples repaired within 50 ms, not Fast DDS's 3 s heartbeat.
    assert "<heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>" in xml
