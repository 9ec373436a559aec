# Per-thruster commands from the thruster interpreter to the vehicle's motors (the simulator).
std_msgs/Header header
# seq of the BodyCommand these commands were allocated from (0 when stopped by the watchdog).
uint32 body_seq
# Thruster names, in the vehicle file's order.
string[] name
# Demanded thrust per thruster, N (positive along the thruster's direction).
float64[] thrust
# Demanded steering angle per thruster, rad (0 for fixed thrusters).
float64[] angle
