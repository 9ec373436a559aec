"""The cores' errors: one family under UvError, and bad arguments named as ConfigErrors."""

from __future__ import annotations

import importlib
import inspect
import math
import pkgutil
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import uv_control_nodes.core
import uv_sim_node.core
from uv_sim_node.core.current import CurrentModel, CurrentSpec
from uv_sim_node.core.disturbance import WrenchSchedule, manipulator_pulse
from uv_sim_node.core.dynamics import RigidBodyModel
from uv_sim_node.core.errors import ConfigError, UvError
from uv_sim_node.core.kinematics import quaternion_to_euler, rotation_matrix, skew
from uv_sim_node.core.link_model import LinkModel, LinkSpec
from uv_sim_node.core.sonar import measure, sweep_angle, sweep_samples_per_period
from uv_sim_node.core.terrain import load_terrain, rough_profile
from uv_sim_node.core.thrusters import ThrusterBank
from uv_sim_node.core.two_view import frame_times, hull_outline
from uv_sim_node.core.vehicle import load_vehicle

CORES = (uv_sim_node.core, uv_control_nodes.core)


def _core_error_classes() -> list[type[BaseException]]:
    """Every exception class defined (not imported) in a module of either package's core."""
    found: list[type[BaseException]] = []
    for package in CORES:
        for info in pkgutil.iter_modules(package.__path__, f"{package.__name__}."):
            module = importlib.import_module(info.name)
            found += [
                obj
                for _, obj in inspect.getmembers(module, inspect.isclass)
                if issubclass(obj, BaseException) and obj.__module__ == module.__name__
            ]
    return found


def test_every_core_error_class_is_a_uv_error() -> None:
    """A shell's one ``except UvError`` catches whatever a core raises on purpose."""
    classes = _core_error_classes()
    assert len(classes) >= 10  # ConfigError, ModelError, DesignError, TangError, ...
    assert [c.__qualname__ for c in classes if not issubclass(c, UvError)] == []


def test_input_errors_stay_value_errors() -> None:
    """Errors about a bad input are also ValueErrors, so ``except ValueError`` callers work."""
    names = {c.__name__: c for c in _core_error_classes()}
    for name in ("ConfigError", "DesignError", "TangError", "ServoError", "RequestError"):
        assert issubclass(names[name], ValueError), name


_MDL6 = load_vehicle("mdl6")
_ALVIN = load_vehicle("alvin")
_FLAT = load_terrain("flat")

# (call, the field the error must name, the value it must show): one per kind of check.
BAD_CALLS: list[tuple[str, Callable[[], Any], str, Any]] = [
    ("current spec", lambda: CurrentSpec(turbulence_std=-0.1), "turbulence_std", -0.1),
    ("current dt", lambda: CurrentModel(CurrentSpec()).step(0.0), "dt", 0.0),
    ("current n", lambda: CurrentModel(CurrentSpec()).series(-1, 0.1), "n", -1),
    ("wrench times", lambda: WrenchSchedule((-1.0,), ((0.0,) * 6,)), "times[0]", -1.0),
    ("wrench length", lambda: manipulator_pulse(0.0, 1.0, [1.0, 2.0]), "wrench", [1.0, 2.0]),
    ("pulse duration", lambda: manipulator_pulse(0.0, 0.0, [0.0] * 6), "duration", 0.0),
    ("per_step start", lambda: WrenchSchedule().per_step(3, 0.01, -1), "start", -1),
    (
        "dynamics tau",
        lambda: RigidBodyModel(_MDL6).derivatives([0] * 12, [0] * 5, [0] * 3),
        "tau",
        (5,),
    ),
    (
        "dynamics dt",
        lambda: RigidBodyModel(_MDL6).step([0] * 12, [0] * 6, [0] * 3, -1.0),
        "dt",
        -1.0,
    ),
    ("euler shape", lambda: rotation_matrix([0.0, 0.0]), "euler", (2,)),
    ("skew shape", lambda: skew([0.0] * 4), "a", (4,)),
    ("quaternion shape", lambda: quaternion_to_euler([0.0, 0.0, 1.0]), "quaternion", (3,)),
    ("link spec", lambda: LinkSpec(loss_probability=1.5), "LinkSpec.loss_probability", 1.5),
    (
        "link direction",
        lambda: LinkModel(LinkSpec()).poll(0.0, "sideways"),
        "direction",
        "sideways",
    ),
    ("link range", lambda: LinkModel(LinkSpec()).submit(0.0, "up", None, 1, -2.0), "range_m", -2.0),
    (
        "sonar noise",
        lambda: measure(_FLAT, np.zeros(3), np.zeros(3), _ALVIN.sonars[0], noise_std=0.1),
        "noise_std",
        0.1,
    ),
    ("sweep samples", lambda: sweep_angle(0, 0, 1.0, 0.0), "samples_per_period", 0),
    ("sweep period", lambda: sweep_samples_per_period(math.nan, 10.0), "period", math.nan),
    (
        "rough spacing",
        lambda: rough_profile(10.0, -1.0, 50.0, 1.0, 5.0, rng=np.random.default_rng(0)),
        "spacing",
        -1.0,
    ),
    ("thruster dt", lambda: ThrusterBank(_MDL6.thrusters).step([0.0] * 6, None, 0.0), "dt", 0.0),
    ("hull height", lambda: hull_outline(2.0, 0.0), "height", 0.0),
    ("frame every", lambda: frame_times(0.0, 1.0, -1.0), "every", -1.0),
]


@pytest.mark.parametrize(
    ("call", "field", "value"), [c[1:] for c in BAD_CALLS], ids=[c[0] for c in BAD_CALLS]
)
def test_a_bad_argument_is_a_config_error_naming_field_and_value(
    call: Callable[[], Any], field: str, value: Any
) -> None:
    """A user's bad argument to a public core function names the field and the value."""
    with pytest.raises(ConfigError) as info:
        call()
    assert info.value.field == field
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(info.value.value)
    else:
        assert info.value.value == value
    assert str(info.value).startswith(f"{field}: ")
