# The paper's desired trajectory (Fig. 6, §4.1): one skew-sine wave in both directions,
# turntable and arm out and back simultaneously.
#
# Each motion is s(τ) = h·(τ − sin 2πτ / 2π), τ = t/T: peak velocity 2h/T, peak
# acceleration 2πh/T². Times are multiples of the 7 ms sample time, so segment boundaries
# fall on samples (total 7.000 s = 1000 samples).
#
#   turntable: 1.0 rad in 2.8 s  -> 0.71 rad/s (limit 1.57), 0.80 rad/s² (limit 1.57)
#   arm:       0.5 m   in 2.8 s  -> 0.36 m/s   (limit 1.0),  0.40 m/s²   (limit 5.0)
#   positions: turntable −0.5 … +0.5 rad; arm −0.20 … +0.30 m (stroke −0.270 … +0.365 m)
description: single skew-sine wave, both axes out and back (paper Fig. 6)
# sample_time: 0.007   # s; omitted: the profile's controller sample time
start:
  turntable: -0.5      # rad
  arm: -0.2            # m
rest_before: 0.35      # s at rest before the first segment
dwell: 0.7             # s at rest between out and back
rest_after: 0.35       # s at rest after the last segment
waves: 1               # the list below is one wave
segments:
  - duration: 2.8      # out, s
    turntable: {stroke: 1.0}   # rad; moves for the whole segment
    arm: {stroke: 0.5}         # m
  - duration: 2.8      # back
    turntable: {stroke: -1.0}
    arm: {stroke: -0.5}
