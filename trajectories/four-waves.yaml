# The nominal path of the robot experiments (paper §4.3, Fig. 11): four skew-sine waves,
# so that the adaptive controller has a long enough trajectory to estimate its parameters.
#
# One wave = out, then back; the list of segments below is one wave, repeated `waves` times.
# The arm moves faster than the turntable and rests for the end of each segment.
# Times are multiples of the 7 ms sample time (total 23.80 s = 3400 samples):
#   0.35 rest + 4 × (2.45 out + 0.35 dwell + 2.45 back) + 3 × 0.70 dwell + 0.35 rest.
#
#   turntable: 1.0 rad in 2.45 s -> 0.82 rad/s (limit 1.57), 1.05 rad/s² (limit 1.57)
#   arm:       0.5 m   in 2.10 s -> 0.48 m/s   (limit 1.0),  0.71 m/s²   (limit 5.0)
#   positions: turntable −0.5 … +0.5 rad; arm −0.20 … +0.30 m (stroke −0.270 … +0.365 m)
description: four skew-sine waves, both axes out and back (paper §4.3)
start:
  turntable: -0.5      # rad
  arm: -0.2            # m
rest_before: 0.35      # s
dwell: 0.35            # s at rest after each segment, unless the segment says otherwise
rest_after: 0.35       # s
waves: 4
segments:
  - duration: 2.45     # out, s
    turntable: {stroke: 1.0}                 # rad, over the whole segment
    arm: {stroke: 0.5, duration: 2.1}        # m, in 2.1 s, then at rest
  - duration: 2.45     # back
    turntable: {stroke: -1.0}
    arm: {stroke: -0.5, duration: 2.1}
    dwell: 0.7         # s between waves
