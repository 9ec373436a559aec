# The RCV-150 under a constant surge demand of 100 N for 5 s, then none (the issue's example
# form); no current. Terminal speed under 100 N would be sqrt(100 / 2633) = 0.195 m/s.
vehicle: rcv150
duration: 20.0
dt: 0.01
initial: {position: [0, 0, 10], euler_deg: [0, 0, 0], velocity: [0, 0, 0, 0, 0, 0]}
current: {velocity_ned: [0.0, 0.0, 0.0]}
inputs:
  body_wrench:
    - [0.0, 100, 0, 0, 0, 0, 0]
    - [5.0, 0, 0, 0, 0, 0, 0]
