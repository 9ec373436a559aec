# Depth from the vehicle's pressure sensor: NED z of the body origin, m, positive down.
# (No stamped scalar exists among the standard messages.)
std_msgs/Header header
float64 depth
