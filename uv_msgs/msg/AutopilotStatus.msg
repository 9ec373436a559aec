# What the ALVIN autopilot (ch. 7: TANG + ALVIN servo) estimates and does.
std_msgs/Header header
# rad, the bottom slope fitted at the end of the last sweep (positive: the bottom rises ahead).
float64 slope
# m, the fitted bottom line's offset from the vehicle (TANG's C), and the fit's point count.
float64 offset
uint32 fit_points
# rad, the commanded angle of the second (track) sonar, positive nose-up.
float64 track_angle
# m, the second sonar's last range, whether it was valid and trusted, and the wanted range.
float64 track_range
bool track_valid
float64 wanted_range
# m, the servo's dead zone and hysteresis chosen from the reconstructed terrain.
float64 dead_zone
float64 hysteresis
# The vertical props' bang-bang command: -1 up, 0 off, +1 down.
int8 vertical_command
uint32 switchings
float64 switchings_per_minute
bool trouble
string reason
