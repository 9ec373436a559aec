# Graph tests: 1x vs 10x. Open-loop surge then a turn, then coast; no current.
vehicle: rcv150
duration: 8.0
dt: 0.01
initial: {position: [0, 0, 10]}
inputs:
  body_wrench:
    - [0.0, 400.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    - [3.0, 400.0, 0.0, 0.0, 0.0, 0.0, 100.0]
    - [5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
graph: {state_rate: 25.0}
