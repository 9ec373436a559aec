# True state of the simulated vehicle (world side: for recording, plots and tests, not for
# controllers). header.frame_id: map_ned.
std_msgs/Header header
# Position in NED, m (x north, y east, z down = depth).
float64[3] position
# Euler angles zyx, rad: roll phi, pitch theta, yaw psi.
float64[3] euler
# Body FRD velocities u, v, w (m/s) and p, q, r (rad/s).
float64[6] velocity
# Body wrench the thrusters apply now, N and N*m.
float64[6] thrust_wrench
# Actual thrust (N) and steering angle (rad) per thruster, vehicle-file order.
float64[] thrust
float64[] angle
# body_seq of the last ThrusterCommand applied.
uint32 applied_body_seq
# Distance to the bottom straight below, m (NaN when no bottom below).
float64 altitude
# Water current at the vehicle, NED, m/s.
float64[3] current
