"""The graph run.sh starts (core/graph_plan.py): which nodes, wired how, waiting for whom."""

from __future__ import annotations

import pytest

from uv_control_nodes.core.graph_plan import CONTROLLER_NODES, plan_graph
from uv_control_nodes.core.modes import AUTOMATIC, Mode
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.sync import Pacing


def _params(plan: object, exe: str) -> dict[str, str]:
    node = next(n for n in plan.nodes if n.executable == exe)  # type: ignore[attr-defined]
    return dict(node.params)


def test_every_automatic_mode_has_its_controller_node() -> None:
    """The one table of mode -> controller node covers every automatic mode."""
    assert set(CONTROLLER_NODES) == set(AUTOMATIC)


@pytest.mark.parametrize(
    ("scenario", "controller"),
    [("orientation_step", "orientation_controller"), ("position_step", "position_controller"),
     ("bottom_follow_wall", "bottom_follower"), ("alvin_flat", "alvin_autopilot")],
)  # fmt: skip
def test_a_closed_loop_scenario_runs_its_controller_under_the_supervisor(
    scenario: str, controller: str
) -> None:
    """The controller's output is remapped to its own topic, which the supervisor (started in
    the scenario's mode, waiting for teleop's first command) forwards; teleop is the manual
    source; the simulator starts last."""
    plan = plan_graph(load_scenario(scenario))
    names = [n.executable for n in plan.nodes]
    assert names == ["link", "thruster_interpreter", "supervisor", "teleop", controller,
                     "simulator"]  # fmt: skip
    node = plan.nodes[4]
    assert node.remaps == (("/surface/body_command", f"/surface/{plan.mode}/body_command"),)
    supervisor = _params(plan, "supervisor")
    assert supervisor["mode"] == plan.mode
    assert supervisor["wait_for_source"] == "teleop"
    sim = plan.nodes[-1]
    assert not sim.sim_time
    assert all(n.sim_time for n in plan.nodes[:-1])


def test_open_loop_plays_the_schedule_as_the_manual_source() -> None:
    """No teleop, no controller: the command player on teleop's topic, the supervisor in
    manual."""
    plan = plan_graph(load_scenario("default"))
    player = next(n for n in plan.nodes if n.executable == "command_player")
    assert player.remaps == (("/surface/body_command", "/surface/teleop/body_command"),)
    assert "teleop" not in [n.executable for n in plan.nodes]
    assert _params(plan, "supervisor")["mode"] == Mode.MANUAL.value


def test_sync_names_the_participants_and_realtime_waits_for_the_first_command() -> None:
    """sync: the world waits for the link's two directions, the interpreter, the supervisor
    and the controller; realtime: for the first command instead."""
    sync = plan_graph(load_scenario("position_step"), pacing="sync", realtime_factor=0)
    assert sync.pacing is Pacing.SYNC
    assert sync.participants == ("link/down", "link/up", "thruster_interpreter", "supervisor",
                                 "position_controller")  # fmt: skip
    sim = _params(sync, "simulator")
    assert sim["sync_participants"] == str(list(sync.participants))
    assert "wait_for_command" not in sim
    assert sim["realtime_factor"] == "0.0"
    assert all(dict(n.params)["pacing"] == "sync" for n in sync.nodes if n.sim_time)
    real = _params(plan_graph(load_scenario("position_step")), "simulator")
    assert real["wait_for_command"] == "true"
    assert "sync_participants" not in real


def test_the_recorder_is_told_every_node_and_the_world_waits_for_it() -> None:
    """With a bag: bag_record (not on sim time) before the simulator, which waits for its
    ready subscription and counts it among the fix's readers."""
    plan = plan_graph(load_scenario("position_step"), bag="/tmp/bag")
    assert plan.recorder is not None
    assert [n.executable for n in plan.nodes][-2:] == ["bag_record", "simulator"]
    nodes = _params(plan, "bag_record")["nodes"]
    for name in ("link", "supervisor", "position_controller", "simulator"):
        assert f"'{name}'" in nodes
    waits = _params(plan, "simulator")["wait_for_subscribers"]
    assert "'/bag_recorder/ready=1'" in waits
    assert "'/surface/position_fix=3'" in waits, "supervisor, position controller, recorder"


def test_the_view_only_listens_it_is_never_waited_for() -> None:
    """--view: foxglove_view before the simulator, on the given port, with the scenario; not a
    sync participant, not among the /clock readers the world waits for, not a recorder's node."""
    scenario = load_scenario("position_step")
    bare = plan_graph(scenario, pacing="sync", bag="/tmp/bag")
    plan = plan_graph(scenario, pacing="sync", bag="/tmp/bag", view_port=8766)
    assert [n.executable for n in plan.nodes][-2:] == ["foxglove_view", "simulator"]
    view = _params(plan, "foxglove_view")
    assert view == {"scenario": scenario.source, "port": "8766"}
    assert not next(n for n in plan.nodes if n.executable == "foxglove_view").sim_time
    assert plan.participants == bare.participants
    assert _params(plan, "simulator") == _params(bare, "simulator")
    assert "foxglove_view" not in _params(plan, "bag_record")["nodes"]
    assert all(n.executable != "foxglove_view" for n in bare.nodes)


@pytest.mark.parametrize(
    ("options", "message"),
    [({"pacing": "fast"}, "--pacing: must be one of realtime, sync"),
     ({"realtime_factor": 0}, "realtime_factor: must be > 0 (got 0)"),
     ({"realtime_factor": -2.0}, "realtime_factor: must be > 0"),
     ({"pacing": "sync", "realtime_factor": -1}, "realtime_factor: must be >= 0"),
     ({"duration": -1}, "duration: must be >= 0 (got -1)"),
     ({"duration": float("nan")}, "duration: must be >= 0")],
)  # fmt: skip
def test_bad_options_name_the_option_and_the_value(
    options: dict[str, object], message: str
) -> None:
    """A bad option is refused before anything starts, naming it and its value."""
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        plan_graph(load_scenario("default"), **options)  # type: ignore[arg-type]
