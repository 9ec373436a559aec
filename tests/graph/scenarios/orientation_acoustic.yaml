# Graph tests: Fig. 4.6's orientation step on mdl6 750 m below the ship (0.5 s one-way at
# 1500 m/s) over an acoustic link: every command reaches the vehicle range / c plus its
# serialisation later (the sensors take as long to come up). 300 kbit/s: the report's 30
# kbit/s cannot carry a 50 Hz IMU (~2.6 kbit a message), whose queue would then decide when
# the controller samples.
name: orientation_acoustic
vehicle: mdl6
duration: 20.0
dt: 0.01
seed: 1
initial: {position: [0.0, 0.0, 750.0]}
link: {mode: acoustic, sound_speed: 1500.0, bit_rate: 300000.0}
control:
  mode: orientation
  sample_time: 0.05
  poles: {wn: 0.7, zeta: 0.6, p3: 1.0}
  setpoints:
    - [0.0, 18.0, 30.0, 10.0]
