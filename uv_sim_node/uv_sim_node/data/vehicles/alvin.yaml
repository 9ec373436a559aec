# WHOI DSV ALVIN (Kazerooni & Sheridan 1982, ch. 7 and ch. 8; DESIGN §4).
# Format: docs/vehicle_file.md. SI units, body FRD (x forward, y starboard, z down), origin at
# the centre of buoyancy.
#
# Conversions: 1 lb = 0.45359237 kg, 1 lbf = 4.4482216 N, 1 ft = 0.3048 m, 1 in = 0.0254 m,
# 1 mph = 0.44704 m/s, g = 9.80665 m/s^2, sea water rho = 1025 kg/m^3.
#
# Report figures -> SI:
#   dry weight 34600 lb                 -> mass 15694.296 kg, W = 153908.468 N
#   "hover at neutral buoyancy"         -> B = W
#   length 23 ft, beam 8.5 ft           -> L = 7.0104 m, b = 2.5908 m
#   CG 22 in below the CB               -> r_g = [0, 0, 0.5588] m
#   radius of gyration 2.0 ft = 0.6096 m -> I_cg = m k^2 = 5832.191 kg m^2. The report gives one
#     figure; we apply it to all three axes, about the CG (a radius of gyration is about the
#     mass centre). The loader adds m |r_g|^2 for x and y (inertia_about: cg). For pitch and yaw
#     of a 7 m hull this is small (a uniform body would be ~L/4 = 1.75 m), but the report
#     ignores ALVIN's rotation anyway (ch. 7: the CG offset keeps it level).
#
# DRAG (report: coefficients forward 0.20, up 0.33, down 0.26; no reference areas given).
# Quadratic coefficient C = rho Cd A / 2 with these reference areas:
#   forward: frontal area of a body of beam b, A_x = pi b^2 / 4 = 5.2718 m^2
#            -> C_x = 0.5 * 1025 * 0.20 * 5.2718 = 540.358 N/(m/s)^2
#   vertical: planform ellipse, A_z = pi L b / 4 = 14.2648 m^2
#            -> up   (w < 0): 0.5 * 1025 * 0.33 * 14.2648 = 2412.539 N/(m/s)^2
#            -> down (w > 0): 0.5 * 1025 * 0.26 * 14.2648 = 1900.788 N/(m/s)^2
#   Check against the report's speeds: the 80 lb stern prop gives sqrt(355.858/540.358) =
#   0.812 m/s = 1.82 mph forward (cruise 1.2, emergency 2.2 mph); the two 65 lb control props
#   give 1.10 mph up and 1.23 mph down (cruise 1.0 mph vertical). Consistent.
#   Not in the report (assumed): reverse surge = forward; sway as "up" (0.33 on A_z); rotational
#   drag by strip theory, C = rho Cd w l^4 / 64 with Cd 0.33:
#     pitch, yaw (width b, length L): 0.5*1025*0.33*2.5908*7.0104^4/32 = 33072.19 N m/(rad/s)^2
#     roll (width L, length b):       0.5*1025*0.33*7.0104*2.5908^4/32 = 1669.31 N m/(rad/s)^2
#
# THRUSTERS (ch. 8): stern prop 80 lb (355.858 N), time constant 1 s, steered by a motor with a
# 0.2 s time constant, 10 deg/s, at most +-25 deg. Two control props 65 lb (289.134 N) each,
# time constant 0.3 s, "rate of direction change" right 26 deg/s, left 30 deg/s. Reverse thrust
# is not given: taken equal to forward (reversible hydraulic motors). The control props are
# modelled vertical at zero angle and trainable fore-aft about the body y axis at the report's
# rates; the report gives no training limit or motor lag for them: +-90 deg and 0.2 s (the stern
# motor's) are assumptions.
name: alvin
# m, L x W x H: length 23 ft and beam 8.5 ft; the report gives no height, so the hull is drawn
# as a body of revolution (height = beam), which is how its rotational drag is derived above.
dimensions: [7.0104, 2.5908, 2.5908]
description: >-
  WHOI DSV ALVIN (Kazerooni & Sheridan 1982, ch. 7-8). Steered stern propeller plus two
  vertical control propellers; CG 22 in below the CB; two steerable 100 kHz sonars.
mass: 15694.296             # kg (34600 lb)
buoyancy: 153908.4678684     # N, neutral: B = W = m g exactly (15694.296 * 9.80665)
r_g: [0.0, 0.0, 0.5588]     # m (22 in below the CB)
r_b: [0.0, 0.0, 0.0]        # m
inertia: [5832.191, 5832.191, 5832.191]   # kg m^2 about the CG: m (2.0 ft)^2
inertia_about: cg
# Index:          u         v          w          p          q          r
drag_quadratic:         [540.358, 2412.539, 1900.788, 1669.31, 33072.19, 33072.19]  # nu_r,i >= 0
drag_quadratic_reverse: [540.358, 2412.539, 2412.539, 1669.31, 33072.19, 33072.19]  # nu_r,i < 0
drag_linear: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
added_mass: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # the report has no added mass
thrusters:
  - name: stern
    position: [-3.5, 0.0, 0.0]      # m, at the stern (L/2 = 3.505 m), on the CB height
    direction: [1.0, 0.0, 0.0]      # positive pushes forward
    max_forward: 355.858            # N (80 lb)
    max_reverse: 355.858            # N (assumed = forward)
    time_constant: 1.0              # s
    steering:
      axis: [0.0, 0.0, 1.0]         # a positive angle turns the thrust to starboard (bow to port)
      max_angle: 0.4363323          # rad (25 deg)
      max_rate: 0.1745329           # rad/s (10 deg/s)
      time_constant: 0.2            # s
  - name: port_control
    position: [0.0, -1.6, 0.0]      # m, amidships, outboard of the 1.295 m half-beam
    direction: [0.0, 0.0, 1.0]      # positive pushes down
    max_forward: 289.134            # N (65 lb)
    max_reverse: 289.134
    time_constant: 0.3              # s
    steering:
      axis: [0.0, 1.0, 0.0]         # a positive angle tilts the thrust forward
      max_angle: 1.5707963          # rad (90 deg, assumed)
      max_rate: 0.5235988           # rad/s (left prop 30 deg/s)
      time_constant: 0.2            # s (assumed)
  - name: starboard_control
    position: [0.0, 1.6, 0.0]
    direction: [0.0, 0.0, 1.0]
    max_forward: 289.134
    max_reverse: 289.134
    time_constant: 0.3
    steering:
      axis: [0.0, 1.0, 0.0]
      max_angle: 1.5707963
      max_rate: 0.4537856           # rad/s (right prop 26 deg/s)
      time_constant: 0.2
# Two vertically steerable sonars (ch. 7): "sweep" scans mechanically (subroutine MOTOR7),
# "track" is pointed by TANG so that it reads about 40 ft. Data sheet: 2 Hz, 0.1 m resolution,
# 33 m typical range, 100 kHz, transducer 12.4 cm in diameter -> beam width ~ 70 deg * lambda/D
# = 70 * 0.015/0.124 = 8.5 deg. Readings beyond 40 ft = 12.192 m are not trusted. Minimum range
# is not given: 0.5 m assumed (ring-down of a 100 kHz transducer). Both start at 45 deg down.
sonars:
  - name: sweep
    position: [3.2, 0.0, 0.8]       # m, under the bow
    pitch: -0.7853982               # rad (-45 deg) before the first command
    max_range: 33.0
    min_range: 0.5
    rate: 2.0
    field_of_view: 0.1483530        # rad (8.5 deg)
    steerable: true
    trusted_range: 12.192           # m (40 ft)
    resolution: 0.1
  - name: track
    position: [3.2, 0.0, 0.8]
    pitch: -0.7853982
    max_range: 33.0
    min_range: 0.5
    rate: 2.0
    field_of_view: 0.1483530
    steerable: true
    trusted_range: 12.192
    resolution: 0.1
