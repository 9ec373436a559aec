# Graph tests: the RCV-150 750 m below the ship (0.5 s one-way at 1500 m/s), acoustic link with
# a bit rate high enough that serialisation is a small, computed part of the delay.
vehicle: rcv150
duration: 60.0
dt: 0.01
initial: {position: [0, 0, 750]}
link: {mode: acoustic, sound_speed: 1500.0, bit_rate: 30000.0}
