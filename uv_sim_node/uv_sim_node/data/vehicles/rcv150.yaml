# Hydro Products RCV-150 tethered ROV (Kazerooni & Sheridan 1982, ch. 8 and its data sheet;
# DESIGN §4). Format: docs/vehicle_file.md. SI units, body FRD (x forward, y starboard, z down),
# origin at the geometric centre = centre of buoyancy.
#
# Conversions used: 1 lb = 0.45359237 kg, 1 lbf = 4.4482216 N, 1 ft = 0.3048 m, 1 in = 0.0254 m,
# 1 kn = 1852/3600 m/s = 0.514444 m/s, g = 9.80665 m/s^2.
#
# Report figures -> SI:
#   weight in air 1060 lb               -> mass 480.808 kg, W = m g = 4715.115 N
#   15 lb positively buoyant            -> B = W + 15 lbf = 4781.838 N (B - W = 66.723 N)
#   58.5 x 51.5 x 44.5 in (L x W x H)   -> 1.486 x 1.308 x 1.130 m
#   I_x = I_y = I_z = 2560 lb ft^2      -> 107.879 kg m^2 (the report's equations on p. 31 take
#                                          I about the origin, so that is how we read it)
#   C_x = C_y = C_z = 55 lb/(ft/s)^2    -> 2633.414 N/(m/s)^2 (F = C V^2)
#   C_phi = C_theta = C_psi = 150 lb ft/(rad/s)^2 -> 203.373 N m/(rad/s)^2
#   Z_g = 3 (text: 2 to 4 in)           -> r_g = [0, 0, 0.0762] m (CG below the CB)
#   max speeds: 2 kn fwd, 1.5 kn rev, 1 kn lateral, 1 kn vertical, yaw 90 deg/s
#
# THRUST PER THRUSTER (not given in the report; derived from the max speeds and the drag):
#   Surge, two aft thrusters in parallel, at full speed thrust = drag:
#     forward: 2 T_f = C_x (2 kn)^2 = 2633.414 * 1.028889^2 = 2787.765 N -> T_f = 1393.9 N each
#     reverse: 2 T_r = C_x (1.5 kn)^2 = 2633.414 * 0.771667^2 = 1568.118 N -> T_r = 784.1 N each
#     (reverse/forward = 0.56, typical of a propeller in a Kort nozzle)
#   Vertrans, two thrusters tilted 45 deg from the vertical, port one toward port, starboard one
#   toward starboard (sum = heave, difference = sway, DESIGN §4). 45 deg is what makes the same
#   thrust give the same 1 kn laterally and vertically, as the data sheet says; the tilt is
#   otherwise not given (Fig. 2 of the data sheet is missing from the scan).
#     drag at 1 kn: C (1 kn)^2 = 2633.414 * 0.514444^2 = 696.941 N
#     diving at 1 kn also has to beat the net buoyancy B - W = 66.723 N:
#       2 T cos(45 deg) = 696.941 + 66.723  ->  T = 540.0 N each, both directions
#     (then rising reaches 1.09 kn and sway 2 T sin 45 = 763.7 N gives 1.05 kn)
#   Yaw: a pure turn (no net surge) runs the aft thrusters at +T and -T, so the reverse limit
#   784.1 N sets it. Drag at 90 deg/s: 203.373 * (pi/2)^2 = 501.80 N m = 2 * 784.1 * y
#     -> y = 0.320 m: the aft thrusters sit 0.32 m either side of the centre line, which fits
#        two 10 in (0.254 m) Kort nozzles side by side in a 1.31 m wide frame.
#   Thrust lines: the aft thrusters act through z = 0 (CB height). The report (ch. 5.3) says the
#   pitch from forward acceleration dies out once the speed is steady, which needs the surge
#   thrust to pass through the centre of drag (the origin).
#   Time constant: not given for the RCV-150; 0.3 s, the figure the report gives for ALVIN's
#   hydraulic control props (the RCV-150 thrusters are hydraulic too, ~3 hp each).
#
# Not modelled here: the 500 ft x 0.6 in tether (the report recommends tether drag at the
# attach point on top of the vehicle; a disturbance model, DESIGN §3).
name: rcv150
dimensions: [1.486, 1.308, 1.130]   # m, L x W x H (58.5 x 51.5 x 44.5 in)
description: >-
  Hydro Products RCV-150 (Kazerooni & Sheridan 1982, ch. 8). Four fixed 10 in thrusters in Kort
  nozzles: two aft longitudinal (sum = surge, difference = yaw), two vertrans at 45 deg on the
  upper plane amidships (sum = heave, difference = sway). Pitch and roll gravity-stabilised.
mass: 480.808               # kg (1060 lb)
buoyancy: 4781.838          # N (1060 + 15 lbf)
r_g: [0.0, 0.0, 0.0762]     # m (Z_g = 3 in)
r_b: [0.0, 0.0, 0.0]        # m
inertia: [107.879, 107.879, 107.879]    # kg m^2 about the origin (2560 lb ft^2)
inertia_about: origin
drag_quadratic: [2633.414, 2633.414, 2633.414, 203.373, 203.373, 203.373]
drag_linear: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]    # the report has quadratic drag only
added_mass: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]     # the report has no added mass
thrusters:
  - name: port_aft
    position: [-0.60, -0.32, 0.0]   # m; x: aft end, nozzle centre 0.14 m inside the 0.743 m stern
    direction: [1.0, 0.0, 0.0]      # positive thrust pushes forward
    max_forward: 1393.9             # N, derivation above
    max_reverse: 784.1              # N
    time_constant: 0.3              # s
  - name: starboard_aft
    position: [-0.60, 0.32, 0.0]
    direction: [1.0, 0.0, 0.0]
    max_forward: 1393.9
    max_reverse: 784.1
    time_constant: 0.3
  - name: port_vertrans
    position: [0.0, -0.50, -0.35]   # m; amidships, port, upper plane (top of frame at -0.565)
    direction: [0.0, -0.7071068, 0.7071068]  # positive pushes down and to port (45 deg tilt)
    max_forward: 540.0
    max_reverse: 540.0
    time_constant: 0.3
  - name: starboard_vertrans
    position: [0.0, 0.50, -0.35]
    direction: [0.0, 0.7071068, 0.7071068]   # positive pushes down and to starboard
    max_forward: 540.0
    max_reverse: 540.0
    time_constant: 0.3
# Bottom-following sonars (report Fig. 6.1, DESIGN §5/§6): A looks ahead, B astern, C and D
# straight down at bow and stern. The report gives no sonar data for the RCV-150 (its sheet lists
# an altimeter and a search sonar); we use altimeter-class figures like ALVIN's 100 kHz sonar
# (33 m typical): 30 m max range, 0.3 m blanking, 10 Hz (two-way travel time at 30 m is 40 ms,
# so 10 Hz leaves margin), a 10 deg beam. 30 m is well beyond the few metres a bottom follower
# keeps, so "no echo" means "far", not "blind".
sonars:
  - name: A
    position: [0.743, 0.0, 0.0]     # m, bow (half of 1.486 m)
    pitch: 0.0                      # rad, straight ahead
    max_range: 30.0
    min_range: 0.3
    rate: 10.0
    field_of_view: 0.1745329        # rad (10 deg)
  - name: B
    position: [-0.743, 0.0, 0.0]    # m, stern
    pitch: 3.1415927                # rad, straight back (180 deg)
    max_range: 30.0
    min_range: 0.3
    rate: 10.0
    field_of_view: 0.1745329
  - name: C
    position: [0.60, 0.0, 0.55]     # m, under the bow (bottom of frame at +0.565)
    pitch: -1.5707963               # rad, straight down (-90 deg)
    max_range: 30.0
    min_range: 0.3
    rate: 10.0
    field_of_view: 0.1745329
  - name: D
    position: [-0.60, 0.0, 0.55]    # m, under the stern
    pitch: -1.5707963
    max_range: 30.0
    min_range: 0.3
    rate: 10.0
    field_of_view: 0.1745329
