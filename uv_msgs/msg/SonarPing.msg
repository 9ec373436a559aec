# One ping of a sonar whose beam angle may be commanded (ALVIN's sweeping and second sonars).
# Fixed beams also publish sensor_msgs/Range. header.frame_id: base_link_frd.
std_msgs/Header header
string sonar
# Beam elevation in the body x-z plane at the ping, rad, positive nose-up (-pi/2 = down).
float64 angle
# Range to the first return, m; equals max_range when valid is false.
float64 range
float64 max_range
# False when nothing returned within max_range.
bool valid
# False when valid but beyond the sonar's trusted range (ALVIN: 40 ft).
bool trusted
