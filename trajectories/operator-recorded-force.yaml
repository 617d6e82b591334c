# A teach session driven by a recorded force profile instead of the hand model: the
# forces an operator applied to the handle, as the sensor frame sees them, replayed open
# loop through the sensor and the admittance (an alternative to the hand model).
#
#   rtcli teach trajectories/operator-recorded-force.yaml -o teach.mcap
#
# With the default admittance (arm 10 kg, 100 N s/m; turntable 3 kg m², 30 N m s/rad) a
# steady 20 N radial push moves the arm at about 0.2 m/s, and 15 N tangential at the
# sensor's radius (about 0.7 m) turns the table at about 0.35 rad/s.
description: recorded force profile, a radial push then a tangential one
start:
  turntable: 0.0       # rad
  arm: -0.1            # m
rest_before: 0.5       # s untouched (the sensor tares)
rest_after: 1.0        # s recorded after the last sample
recorded_force:
  samples:             # t (s), F radial, F tangential, F vertical (N), linear in between
    - [0.5, 0.0, 0.0, 0.0]
    - [0.8, 20.0, 0.0, -2.0]
    - [1.8, 20.0, 0.0, -2.0]
    - [2.1, 0.0, 0.0, 0.0]
    - [2.6, 0.0, 0.0, 0.0]
    - [2.9, 0.0, 15.0, -2.0]
    - [4.4, 0.0, 15.0, -2.0]
    - [4.7, 0.0, 0.0, 0.0]
