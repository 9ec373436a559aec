"""``foxglove_export BAG OUT.mcap --scenario S``: a recorded run as the live view shows it.

Writes one MCAP file for the Foxglove app: every topic of the bag, its CDR bytes untouched
with its ``ros2msg`` schema and its bag time (what plots read, as from the bag itself), plus
the view's own channels made from the bag's ``/sim/state``, sonars and set points by the same
core as the live node (``core/foxglove_view.py``): ``/view/tf`` at every state,
``/view/scene`` every ``--scene-period`` s of sim time (the track in it once a second),
``/view/terrain`` at the start and
every ``--terrain-period`` s (so that a seek anywhere in the file finds it). Opened with the
shipped layout (docs/foxglove_layout.json) it shows the same two views and plots as a live
run. A bag does not carry its scenario: ``--scenario`` gives the vehicle and the terrain.

Exit codes: 0 written; 1 the bag is missing, unfinished or corrupt; 2 a bad argument (an
existing OUT is never overwritten), each one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, NoReturn

import foxglove
from foxglove.channels import FrameTransformsChannel, SceneUpdateChannel

from uv_sim_node.core.bags import BagError, BagReader, ensure_type, typestore
from uv_sim_node.core.errors import ConfigError
from uv_sim_node.core.foxglove_view import (
    SCENE_TOPIC,
    TERRAIN_TOPIC,
    TF_TOPIC,
    ViewModel,
    ros2_schema,
)
from uv_sim_node.core.scenario import load_scenario
from uv_sim_node.core.scene import SceneParams
from uv_sim_node.core.stamps import stamp_ns
from uv_sim_node.core.terrain import load_terrain
from uv_sim_node.core.vehicle import load_vehicle

TRACK_NS = 1_000_000_000  # ns of sim time between two tracks in the scene


class _OneLineParser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        print(f"foxglove_export: error: {message}", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(prog="foxglove_export", description=__doc__.splitlines()[0])
    parser.add_argument("bag", type=Path, help="the bag directory")
    parser.add_argument("out", type=Path, help="the MCAP file to write (must not exist)")
    parser.add_argument("--scenario", required=True, help="the run's scenario (name or file)")
    parser.add_argument("--scene-period", type=float, default=0.1, help="s of sim time")
    parser.add_argument("--terrain-period", type=float, default=5.0, help="s of sim time")
    parser.add_argument("--terrain-half-width", type=float, default=15.0, help="m")
    return parser


def _positive(name: str, value: float) -> int:
    """``value`` s as ns, checked > 0."""
    if not value > 0.0:
        raise ConfigError(name, "must be > 0", value)
    return round(value * 1e9)


def export(bag: Path, out: Path, args: argparse.Namespace) -> tuple[int, int]:
    """Write ``out`` from ``bag``; (messages relayed, scene updates written).

    Raises:
        ConfigError: a bad argument or scenario, or ``out`` exists.
        BagError: the bag cannot be read.
    """
    scene_ns = _positive("--scene-period", args.scene_period)
    terrain_ns = _positive("--terrain-period", args.terrain_period)
    scenario = load_scenario(args.scenario)
    if out.exists():
        raise ConfigError("OUT", "exists already; it is never overwritten", str(out))
    terrain = load_terrain(scenario.terrain) if scenario.terrain else None
    model = ViewModel(load_vehicle(scenario.vehicle), terrain,
                      SceneParams(terrain_half_width=args.terrain_half_width))  # fmt: skip
    store = typestore()
    fox = foxglove.Context()
    relayed = scenes = 0
    with BagReader(bag) as reader, foxglove.open_mcap(out, context=fox):
        scene_ch = SceneUpdateChannel(SCENE_TOPIC, context=fox)
        terrain_ch = SceneUpdateChannel(TERRAIN_TOPIC, context=fox)
        tf_ch = FrameTransformsChannel(TF_TOPIC, context=fox)
        channels: dict[str, foxglove.Channel] = {}
        types: dict[str, str] = {}
        for name, info in reader.topics.items():
            if ensure_type(store, info.msgtype):
                types[name] = info.msgtype
                channels[name] = foxglove.Channel(name, schema=ros2_schema(store, info.msgtype),
                                                  message_encoding="cdr", context=fox)  # fmt: skip
        next_scene = next_terrain = next_track = -1
        for topic, t_ns, data in reader.messages(list(channels)):
            channels[topic].log(data, log_time=t_ns)
            relayed += 1
            if topic not in model.inputs:
                continue
            msg: Any = store.deserialize_cdr(data, types[topic])
            if not model.feed(topic, msg):
                continue
            stamp = stamp_ns(msg.header.stamp)
            transforms = model.transforms()
            if transforms is not None:
                tf_ch.log(transforms, log_time=stamp)
            if stamp >= next_terrain:
                next_terrain = stamp + terrain_ns
                update = model.terrain_update(stamp)
                if update is not None:
                    terrain_ch.log(update, log_time=stamp)
            if stamp >= next_scene:
                next_scene = stamp + scene_ns
                track = stamp >= next_track
                if track:  # the growing track once a second of sim time, not in every scene
                    next_track = stamp + TRACK_NS
                scene = model.scene(track=track)
                if scene is not None:
                    scene_ch.log(scene, log_time=stamp)
                    scenes += 1
    return relayed, scenes


def main(argv: list[str] | None = None) -> int:
    """Export; one line and exit code 1 (bag) or 2 (argument) on failure."""
    args = _parser().parse_args(argv)
    try:
        relayed, scenes = export(args.bag, args.out, args)
    except ConfigError as exc:
        print(f"foxglove_export: error: {exc}", file=sys.stderr)
        return 2
    except BagError as exc:
        print(f"foxglove_export: {exc}", file=sys.stderr)
        return 1
    print(f"{args.out}: {relayed} messages of {args.bag} and {scenes} scene updates")
    return 0


if __name__ == "__main__":
    sys.exit(main())
