# A body-axis demand from the surface computer to the vehicle's thruster interpreter.
# header.stamp: sim time the demand was computed; header.frame_id: base_link_frd.
std_msgs/Header header
# Monotonic per sender (wraps at 2^32); the interpreter rejects stale or repeated numbers.
uint32 seq
# Demanded wrench in the body FRD frame: force N (x fwd, y stbd, z down), torque N*m.
geometry_msgs/Wrench wrench
# Who sent it (manual, orientation_controller, ...), for status and logs.
string source
