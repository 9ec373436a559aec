# The supervisor's mode, latched (transient local): published on every change and at ~2 Hz.
std_msgs/Header header
# manual, orientation, position, bottom_follow or alvin_autopilot.
string mode
# Who asked for the mode in force (console, teleop, scenario, fallback).
string owner
# The modes this vehicle may use (the report's rule: the RCV-150 cannot hold position and
# orientation together, so position mode keeps only yaw hold).
string[] available_modes
# Why control last fell back to manual ("" never): operator, link lost, sensor invalid, ...
string last_fallback_reason
# Sim time of that fallback, s (NaN: never).
float64 last_fallback_time
# The last operator request and its answer, for a console ("mode position by console: accepted").
string last_request
# The sources whose body demands are forwarded now, e.g. ["position", "orientation:yaw"].
string[] sources
# False while the link or the vehicle's status has gone quiet.
bool link_ok
