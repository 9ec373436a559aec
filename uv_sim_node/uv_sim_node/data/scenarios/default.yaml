# The default scenario of scripts/run.sh: the RCV-150 open loop over a flat bottom in a current.
# Surge at 1000 N for 10 s (about 70 % of the two aft thrusters' 2788 N), a yaw couple, then
# coast; the current of 0.2 m/s north carries it on. Open loop until the controllers land.
name: default
vehicle: rcv150
terrain: flat
duration: 20.0            # s
dt: 0.01                  # s, physics step
seed: 1
initial: {position: [0.0, 0.0, 10.0], euler_deg: [0.0, 0.0, 0.0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.2, 0.0, 0.0]}
inputs:
  body_wrench:            # rows [t, X, Y, Z, K, M, N], body FRD, N and N*m, held to the next row
    - [0.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [6.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 150.0]
    - [10.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
graph:
  realtime_factor: 1.0
