# The paper's four-wave path over every payload and control-model error, with fixed
# gains and adaptive: 11 loads x 7 model errors x 2 = 154 runs (rtcli sweep).
description: four-wave path, 0-50 kg x model error -30..+30 %, fixed gains and adaptive
grid:
  path: [four-waves.yaml]
  load: [0, 5, 10, 15, 20, 25, 30, 35, 40, 45, 50]
  model_error: [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
  adaptive: [false, true]
