# Graph tests: the RCV-150 at 10 m depth, no inputs of its own (the test sends the commands),
# tether link, no current.
vehicle: rcv150
duration: 60.0
dt: 0.01
initial: {position: [0, 0, 10]}
link: {mode: tether}
