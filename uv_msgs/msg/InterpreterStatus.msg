# Status of the vehicle's thruster interpreter (the report's remote micro).
std_msgs/Header header
# WAITING (no command yet), ACTIVE, WATCHDOG (command stream lost: thrusters stopped).
string state
# Why the last command was rejected or why the thrusters were stopped ("" when fine).
string reason
uint32 last_seq
uint64 accepted
uint64 rejected
# Age of the last accepted command, s of sim time.
float64 command_age
# True when the demand was scaled down to fit the thrusters (direction kept).
bool saturated
float64 scale
