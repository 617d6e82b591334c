# A typical teach session (paper §1, §2.1): the operator takes the 3-D force sensor's handle
# at the arm's free end and leads the arm through four points, dwelling at each, then lets
# go. `rtcli teach` simulates the session (hand → sensor → admittance → position loops →
# robot) and turns the recorded motion into a nominal path for `rtcli feedforward`.
#
#   rtcli teach trajectories/operator-four-points.yaml -o teach.mcap
#
# Timeline (about 19 s): 0.5 s untouched (the sensor tares), then per point a move at the
# hand's pace (a skew-sine in (turntable, arm) peaking at hand.speed along the handle's
# path, 2-3.5 s here) and a dwell, then 0.8 s after release.
# Points stay inside the stroke (-0.270 ... +0.365 m) and the angle range (±pi rad), less
# the guiding's 2 mm / 2 mrad margin.
description: teach session through four points and back to the start
start:
  turntable: -0.5      # rad, where the arm stands when the session begins
  arm: -0.2            # m
rest_before: 0.5       # s nobody touches the handle (tare, at least tare_time + 0.1 s)
rest_after: 0.8        # s recorded after the hand lets go
dwell: 1.2             # s at each point, unless the point says otherwise
points:                # turntable angle (rad), arm position (m)
  - {turntable: 0.0, arm: 0.1}
  - {turntable: 0.5, arm: 0.25}
  - {turntable: 0.2, arm: -0.1, dwell: 1.5}
  - {turntable: -0.5, arm: -0.2}            # back to the start
hand:                  # a simple model of the operator's hand
  stiffness: 1500.0    # N/m: how firmly the hand holds the handle toward where it means it
  damping: 50.0        # N s/m
  speed: 0.25          # m/s: peak speed of the hand's intended motion between points
  max_force: 40.0      # N: the largest horizontal force it applies
  fine_positioning: 0.25  # s: how quickly it corrects the last error at a point
  vertical_force: -3.0 # N: it also presses down a little (the guiding ignores vertical)
tolerance:             # how close the taught path must pass each point
  turntable: 0.001     # rad
  arm: 0.001           # m
