# What a surface-side controller (orientation_controller, position_controller) is using.
# Published at ~5 Hz of sim time and on every change of reason.
# header.stamp: sim time of the sensor sample the status follows.
std_msgs/Header header
# orientation / position.
string name
# The controlled axes (roll, pitch, yaw / x, y, z), in the order of every array below.
string[] active_axes
# The set point in use per active axis: rad (orientation) or m (position).
float64[] setpoint
# s, the controller's sample time.
float64 sample_time
# The placed closed-loop z-plane poles, 3 per active axis, flattened as (re, im) pairs:
# [axis0 p0.re, axis0 p0.im, axis0 p1.re, ..., axis1 p0.re, ...] (6 numbers per axis).
float64[] poles
# The state-feedback gains K, 3 per active axis, flattened.
float64[] gains
# The design model per active axis, flattened: [K1, T s, K2, J kg m^2, C N m s/rad] (5 per axis).
float64[] model
# How many times a design was recomputed online (the first design is not counted).
uint64 redesigns
# Updates whose wall time exceeded the sample time (the report's SMALL SAMPLE TIME).
uint64 overruns
# True when the last demand was limited to the thrusters' reach.
bool saturated
# Why the last set point (or measurement) was refused; "" when fine.
string reason
# True when the controller is in trouble (demand saturated too long, estimate diverging, no
# measurement); the supervisor then falls back to manual with the reason.
bool trouble
