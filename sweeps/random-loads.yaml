# Random payloads and model errors (seeded), each replayed 5 times with adaptation from
# the stored voltages the last replay left: 40 runs of 5 replays (rtcli sweep).
description: four-wave path, 40 random loads and model errors, 5 adaptive replays each
grid:
  path: [four-waves.yaml]
  adaptive: [true]
  generations: [5]
random:
  count: 40
  seed: 7
  load: [0, 50]
  model_error: [-0.3, 0.3]
