# What the bottom follower (ch. 6) sees and does. header.stamp: sim time of the sonar sample.
std_msgs/Header header
# Terrain type ahead: 1 (slope 45..90 deg), 2 (-45..45), 3 (-90..-45); 0 unknown.
uint8 terrain_type
# The servo assignment, e.g. "vertical: CC'/DD' clearance; horizontal: speed".
string assignment
# m, the clearance being held (the range of the sonar the servo uses), NaN when none valid.
float64 clearance
float64 distance_setpoint
# m/s, the speed along the path being held, and its set point.
float64 speed
float64 speed_setpoint
# The sonars A..D: names, validity and ranges (m), in the same order.
string[] sonar_names
bool[] sonar_valid
float64[] sonar_ranges
# True when the mode is in trouble (then the supervisor falls back to manual); reason says why.
bool trouble
string reason
