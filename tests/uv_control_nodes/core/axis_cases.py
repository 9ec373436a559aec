"""Axis models and pole specifications the design and observer tests share."""

from __future__ import annotations

from uv_control_nodes.core.axis_model import AxisModel, linearised_damping

RCV_J = 107.879  # kg m^2, RCV-150 yaw inertia
RCV_CQ = 203.373  # N m/(rad/s)^2, RCV-150 yaw quadratic drag
RCV_LAG = 0.3  # s, thruster lag
RCV_FLOOR = 1.0  # N m s/rad, damping used at rest
MDL6 = AxisModel(K1=1.0, T=2.0, K2=1.0, J=4.0, C=24.0)  # the report's MDL6: 4, 24, TAU = 2 s
MDL6_SPEC = (1.0, 0.7, 1.5)  # wn rad/s, zeta, p3 1/s
RCV_SPEC = (1.5, 0.8, 2.0)


def rcv_yaw(rate: float) -> AxisModel:
    """RCV-150 yaw linearised at a yaw rate (rad/s); K2 = 1 per N m from the aft pair."""
    return AxisModel(1.0, RCV_LAG, 1.0, RCV_J, linearised_damping(RCV_CQ, rate, RCV_FLOOR))


CASES = {
    "mdl6": (MDL6, MDL6_SPEC),
    "rcv_rest": (rcv_yaw(0.0), RCV_SPEC),
    "rcv_0.3": (rcv_yaw(0.3), RCV_SPEC),
    "rcv_1.0": (rcv_yaw(1.0), RCV_SPEC),
}
