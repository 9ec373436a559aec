# Xbox 360 / Xbox One pad, and the Logitech F310 with its switch on "X" (XInput), as Linux's
# xpad driver reports them and as `joy_evdev` (or the ROS joy package) orders them:
#   axes:    0 left stick x (left +1), 1 left stick y (up +1), 2 LT (released +1, pressed -1),
#            3 right stick x (left +1), 4 right stick y (up +1), 5 RT, 6 d-pad x (left +1),
#            7 d-pad y (up +1)
#   buttons: 0 A, 1 B, 2 X, 3 Y, 4 LB, 5 RB, 6 Back, 7 Start, 8 Guide, 9 left stick, 10 right
# Format: docs/teleop.md. Body FRD demands: surge forward +, sway starboard +, heave down +,
# yaw to starboard (clockwise seen from above) +.
name: xbox
description: Xbox 360/One pad or Logitech F310 in X mode (Linux xpad order)
axes:
  surge: {axis: 1, scale: 1.0}     # left stick up: forward
  sway: {axis: 0, scale: -1.0}     # left stick right (-1 on the wire): starboard
  heave: {axis: 4, scale: -1.0}    # right stick up: rise (Z negative)
  yaw: {axis: 3, scale: -1.0}      # right stick right: turn to starboard
buttons:
  deadman: 4                       # LB: held while driving; released = zero demand
  setpoint_mode: 5                 # RB: toggles the sticks between thrusters and set point
  modes:
    manual: 1                      # B
    orientation: 2                 # X
    position: 3                    # Y
    bottom_follow: 0               # A
    alvin_autopilot: 7             # Start
