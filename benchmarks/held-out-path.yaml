description: held-out path (the README's payload figures; no test uses it) - four unequal segments
start:
  turntable: 0.2
  arm: -0.25
rest_before: 0.35
dwell: 0.28
rest_after: 0.35
waves: 1
segments:
  - duration: 2.1
    turntable: {stroke: 0.9}
    arm: {stroke: 0.55, duration: 1.82}
  - duration: 2.52
    turntable: {stroke: -1.3}
    arm: {stroke: -0.25}
  - duration: 1.96
    turntable: {stroke: 0.6, duration: 1.68}
    arm: {stroke: 0.3}
  - duration: 2.8
    turntable: {stroke: -0.2}
    arm: {stroke: -0.6, duration: 2.38}
