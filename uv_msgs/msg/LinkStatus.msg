# State of the tether / acoustic link between the surface and the vehicle computers.
std_msgs/Header header
# "tether" or "acoustic".
string mode
# One-way propagation delay now, s (range / sound speed; 0 for the tether).
float64 delay
float64 range
float64 bit_rate
# Per direction: index 0 = down (surface to vehicle), 1 = up (vehicle to surface).
uint64[2] sent
uint64[2] delivered
uint64[2] lost
uint64[2] dropped_queue
uint32[2] queued
