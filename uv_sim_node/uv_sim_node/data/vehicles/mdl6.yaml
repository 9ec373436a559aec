# MDL6: the report's orientation-control test vehicle (Kazerooni & Sheridan 1982, appendix,
# subroutine MDL6 called from the orientation-controller program; DESIGN §4).
# Format: docs/vehicle_file.md. SI units, body FRD (x forward, y starboard, z down).
#
# The Fortran is already in consistent (unnamed) units; we read its numbers as SI:
#   WGT=6.            -> mass 6 kg (used as the mass in A(1..3) = (T - drag)/WGT)
#   AIX=AIY=AIZ=4.0   -> inertia 4 kg m^2 on each axis, no products, no CG offset
#   DRX=DRY=DRZ=3.14  -> translational drag  DRX*u*|V|, |V| = total speed
#   DRXX=..=24.0      -> linear rotational damping 24 N m/(rad/s), no quadratic term
#   TAU=2.            -> moments AMX, AMY, AMZ lag the commands U7, U8, U9 by a first-order
#                        lag of 2 s, discretised exactly as PO = EXP(-T/TAU) (what our
#                        ThrusterBank does)
#   TX, TY, TZ        -> forces read straight from the joystick channels AIR(2), AIR(3), AIR(1)
#                        with no lag.
#   No gravity or buoyancy terms appear in A(1..6): the body is neutral with CG at the origin.
name: mdl6
description: >-
  Kazerooni & Sheridan (1982) subroutine MDL6: idealised fully actuated test body, mass 6,
  inertia 4, drag 3.14 u|V|, rotational damping 24, moment actuators with a 2 s lag.
mass: 6.0                   # kg (WGT=6.)
buoyancy: 58.8399           # N, = m g = 6 * 9.80665: neutral (MDL6 has no restoring terms)
r_g: [0.0, 0.0, 0.0]        # m, no CG offset (MDL6 has none)
r_b: [0.0, 0.0, 0.0]        # m
inertia: [4.0, 4.0, 4.0]    # kg m^2 about the origin (AIX, AIY, AIZ = 4.0)
# MDL6 couples the translational drag through the total speed: DRX*u*|V|, |V| = sqrt(u^2 + v^2
# + w^2) (TV in the Fortran). drag_speed_coupled reproduces that exactly; for motion along one
# axis it equals the per-axis form C_i*|u_i|*u_i.
drag_quadratic: [3.14, 3.14, 3.14, 0.0, 0.0, 0.0]   # N/(m/s)^2 (DRX, DRY, DRZ)
drag_speed_coupled: true
drag_linear: [0.0, 0.0, 0.0, 24.0, 24.0, 24.0]      # N m/(rad/s) (DRXX, DRYY, DRZZ)
added_mass: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]          # the report has no added mass

# Idealised actuators (unit_wrench), in allocation order: three moments (the controller's
# outputs U7, U8, U9 through the 2 s lag) and three forces (the joystick's TX, TY, TZ).
# The Fortran clips neither: U7..U9 come from the control law unbounded and the joystick range
# is entered at run time (YMIN, YMAX). The limits below are our choice: large enough not to bind
# in the report's runs (a 30 deg step with the DC gain N ~ w^2*pr*T*J ~ 8..64 asks for
# ~4..35 N m), finite so saturation and allocation have a number. 100 N m against the damping of
# 24 N m/(rad/s) is a terminal rate of ~4.2 rad/s.
# The force actuators get a 0.02 s lag (two 10 ms physics steps): the schema needs a positive
# time constant, and 0.02 s is "immediate" next to every time scale of the body (m/C ~ 2 s).
# 20 N against 3.14 N/(m/s)^2 is a terminal speed of 2.5 m/s.
thrusters:
  - name: roll_moment
    unit_wrench: [0.0, 0.0, 0.0, 1.0, 0.0, 0.0]     # K, N m per unit
    max_forward: 100.0                              # N m
    max_reverse: 100.0                              # N m
    time_constant: 2.0                              # s (TAU=2.)
  - name: pitch_moment
    unit_wrench: [0.0, 0.0, 0.0, 0.0, 1.0, 0.0]     # M
    max_forward: 100.0
    max_reverse: 100.0
    time_constant: 2.0
  - name: yaw_moment
    unit_wrench: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]     # N
    max_forward: 100.0
    max_reverse: 100.0
    time_constant: 2.0
  - name: surge_force
    unit_wrench: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]     # X, N per unit
    max_forward: 20.0                               # N
    max_reverse: 20.0
    time_constant: 0.02                             # s, see above
  - name: sway_force
    unit_wrench: [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]     # Y
    max_forward: 20.0
    max_reverse: 20.0
    time_constant: 0.02
  - name: heave_force
    unit_wrench: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]     # Z (positive down)
    max_forward: 20.0
    max_reverse: 20.0
    time_constant: 0.02
sonars: []
