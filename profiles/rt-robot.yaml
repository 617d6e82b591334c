# The modular rotation-translation robot of the paper ("Adaptive control of a modular
# robot system"): a linear arm on a turntable, two 1 kW DC motors, loads up to 50 kg,
# a 7 ms controller. SI units throughout; each value says where it comes from:
#   [T1]/[T2]  the paper's Tables 1 and 2 (design specifications)
#   [§x]       the paper's text
#   [DS]       a data sheet of that class of part (1 kW disc-armature DC motors,
#              16x20 ball screws, preloaded spur gears), not the paper's own figure
#   [FIT]      derived so that the extended model's modes match the paper's
#              eigenfrequencies (see tests/core/mechanics/test_models.py and `rtcli model modes`)
#   [CTL]      a controller setting chosen for this simulation
name: rt-robot

rotation:
  motor:                       # BBC MC 19P, 1 kW disc-armature DC motor [T2], values [DS]
    resistance: 0.45           # ohm, armature
    inductance: 0.0002         # H, disc armatures have almost no inductance
    torque_constant: 0.30      # N m/A
    emf_constant: 0.30         # V s/rad (= Kt in SI)
    rotor_inertia: 0.0006      # kg m^2, rotor + tacho + encoder disc
    viscous_friction: 0.0001   # N m s/rad, brushes and bearings (b1^R)
    coulomb_friction: 0.04     # N m
    voltage_limit: 120.0       # V, amplifier saturation
    encoder_resolution: 0.00015707963267948966  # rad, 10000 lines x4 on the motor shaft
    tacho_noise: 0.02          # rad/s RMS, tachogenerator ripple and noise
  coupling_stiffness: 3000.0   # N m/rad, motor shaft + coupling to the first pinion [DS]
  coupling_damping: 0.02       # N m s/rad
  pinion_inertia: 0.00005      # kg m^2, first pinion phi1 [DS]
  stages:                      # 4-stage preloaded spur-gear train [§2.2]; i^R = 200 so that
                               # 3000 rpm at the motor give pi/2 rad/s at the table [T2]
    - {ratio: 5.0, stiffness: 20000.0, damping: 0.17, output_inertia: 0.0004}   # phi1 -> phi3
    - {ratio: 5.0, stiffness: 50000.0, damping: 0.6, output_inertia: 0.002}     # phi3 -> phi5
    - {ratio: 4.0, stiffness: 100000.0, damping: 1.9, output_inertia: 0.01}     # phi5 -> phi7
    - {ratio: 2.0, stiffness: 133100.0, damping: 100.0, output_inertia: 7.5}    # phi7 -> table
      # last stage: mesh + table structure [FIT: 18.2 Hz at x = 0, no load];
      # its output inertia is the turntable with everything fixed on it [DS]
  table_viscous_friction: 2.0  # N m s/rad, table bearing (b2^R)
  table_coulomb_friction: 3.0  # N m
  encoder_resolution: 0.00001  # rad, Heidenhain LIDA 360 with x100 subdivision [T2, §2.2]
  angle_min: -3.141592653589793  # rad, working range pi..2 pi [T2]
  angle_max: 3.141592653589793
  velocity_limit: 1.5707963267948966      # rad/s [T2]
  acceleration_limit: 1.5707963267948966  # rad/s^2 [T2]

translation:
  motor:                       # Axem MC 19 PR 26, 1 kW disc-armature DC motor [T1], values [DS]
    resistance: 0.45
    inductance: 0.0002
    torque_constant: 0.30
    emf_constant: 0.30
    rotor_inertia: 0.0006      # kg m^2, rotor + encoder
    viscous_friction: 0.0001
    coulomb_friction: 0.04
    voltage_limit: 120.0
    encoder_resolution: 0.00015707963267948966
    tacho_noise: 0.02
  tacho_inertia: 0.0001        # kg m^2, tachogenerator and coupling hub psi1 [DS]
  shaft_stiffness: 5000.0      # N m/rad, motor to tacho
  shaft_damping: 0.02
  coupling_stiffness: 8000.0   # N m/rad, bellows coupling to the spindle
  coupling_damping: 0.03
  spindle:                     # ball screw with preloaded nut [§2.1]
    lead: 0.02                 # m/rev: 1 m/s at 3000 rpm [T1]
    inertia: 0.00016           # kg m^2
    root_diameter: 0.01435     # m [FIT: 110..134 Hz over the stroke; a 16x20 screw]
    young_modulus: 2.1e11      # Pa, steel
    shear_modulus: 8.1e10      # Pa, steel
    bearing_stiffness: 3.0e7   # N/m, axial locating bearing [DS]
    nut_stiffness: 3.0e7       # N/m, preloaded ball nut [FIT]
    locating_bearing_x: 0.445  # m: motor and locating bearing at the outer end, 80 mm beyond
                               # the stroke, so the loaded spindle is shortest (stiffest) at
                               # x = +0.365 (134 Hz) and longest at x = -0.270 (110 Hz)
    damping_ratio: 0.03        # of critical, screw and nut
  nut_mass: 1.0                # kg, nut s1
  mounting_stiffness: 2.0e8    # N/m, nut to carriage
  mounting_damping: 500.0      # N s/m
  guide_viscous_friction: 40.0 # N s/m, linear guides (b^T)
  guide_coulomb_friction: 20.0 # N

arm:
  moving_mass: 22.0            # kg, hollow-frame arm, carriage and force sensor moving with x
  moving_com_offset: 0.05      # m, its centre of mass at radius x + 0.05
  moving_inertia: 2.64         # kg m^2 about its own centre of mass (1.2 m beam)
  tip_offset: 0.62             # m, the payload at radius x + 0.62 (0.35..0.985 m)
  stroke_min: -0.270           # m [§2.4]
  stroke_max: 0.365            # m [§2.4]
  encoder_length: 1.020        # m, Heidenhain LS 513 [§2.1]
  encoder_resolution: 0.00001  # m, 0.01 mm [T1]
  velocity_limit: 1.0          # m/s [T1]
  acceleration_limit: 5.0      # m/s^2 [T1]
  max_load: 50.0               # kg [T1]

controller:
  sample_time: 0.007           # s, minimal sample time of the SBC 186/03 boards [§4.1]
  computation_delay: 0.007     # s [CTL]: the boards compute for most of the sample (§4.1: 7 ms
                               # is "the minimal sample-time derived from the implementation"),
                               # so the voltage computed from the readings at t_k is written at
                               # the next tick, t_k+1: one sample, which also bounds any shorter
                               # delay. 0 reproduces the paper's simulations (a profile copy).
  pd:                          # eq. 8, volts per unit error [CTL], tuned by benchmarks/tune_pd.py
                               # on the sampled loop (7 ms, the voltage acting one sample late,
                               # as computation_delay says) of the simulation model at both
                               # stroke ends, 0 and 50 kg (`rtcli model margins`). Criterion:
                               # every gain may grow 2.5x and shrink 2.5x without instability
                               # at every point; each gain's smallest margin is at most 4;
                               # within that, each axis's slowest closed-loop pole as fast as
                               # it allows (rotation 6.0 Hz, arm 9.2 Hz). Upper margins at
                               # (-0.27 m, +0.365 m) x (0, 50 kg); none is unstable /2.5:
    kp_rotation_motor: 11.1    # V/rad         4.11 4.06 4.02 3.94
    kp_turntable: 253.0        # V/rad         2.80 2.70 2.63 2.55
    kp_arm: 4020.0             # V/m           2.71 2.90 2.55 2.62
    kd_rotation_motor: 0.124   # V s/rad       2.58 2.57 2.57 2.55
    kd_turntable: 3.92         # V s/rad       2.55 3.00 3.70 23.8
    kd_arm: 27.3               # V s/m         3.95 4.44 3.95 4.45
                               # The smallest margin, 2.55, leaves 2 % to spare. A band of
                               # 2.5-4 at every point is out of reach of a fixed PD: the
                               # turntable's inertia grows 5.6x over stroke and load
                               # (11.2-62.4 kg m^2), and its gains' margins with it.
  adaptation:                  # MRAC after Seraji [§3.2-3.3, CTL]
    reference:                 # eq. 20: e'' + 2 xi w e' + w^2 e = 0 per DOF
      rotation_motor: {damping: 1.0, frequency: 30.0}   # -, rad/s
      turntable: {damping: 1.0, frequency: 30.0}
      arm: {damping: 1.0, frequency: 40.0}
    lyapunov_q:                # Q of P D + D^T P = -Q (symmetric positive definite): the
                               # rates weigh 0.01/w_i^2 of the positions. R then is mostly
                               # the position error: the motor's tacho rate carries the gear
                               # train's 18 Hz ringing and the zero-order hold's lag of a
                               # motor whose back-EMF time constant is about one sample
                               # (0.9 ms x its acceleration); weighted 1/w_i^2, it drove a_r
                               # 16 % off on an exact model (rtcli/core/seraji.py)
      - [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 1.1111111111111112e-05, 0.0, 0.0]
      - [0.0, 0.0, 0.0, 0.0, 1.1111111111111112e-05, 0.0]
      - [0.0, 0.0, 0.0, 0.0, 0.0, 6.25e-06]
    structure: payload         # or paper (eqs. 13/15/24 as written); see rtcli/core/seraji.py
    time_constant: 1.0         # s: a model parameter's error decays with it, on any path;
                               # 5-10x faster is still stable (rtcli study paper, claim 9)
    gain_time_constant: 20.0   # s: a feedback gain at most doubles in it (at error_reference)
    error_reference:           # errors at which the feedback gains adapt at full rate
      rotation_motor: 0.02     # rad (the turntable's, x i^R)
      turntable: 1.0e-4        # rad (10 encoder counts)
      arm: 1.0e-4              # m (10 encoder counts)
    gain_limit: 2.0            # feedback gains stay within 0 .. 2 x the PD's
    normalization: true
    projection: true           # payload 0..60 kg, gains 0..gain_limit x, magnitudes >= 0
    dead_zone: false           # at the encoders' resolution
    update_every: 1            # samples between parameter updates (the paper also tests 20)
    turntable_weight: 0.5      # share of the turntable's error in the rotation motor's
                               # adaptation signal (1 - w: the motor encoder's); see seraji.py
    scale: 1.0                 # all gains x scale (the paper also tests 1/20)
    proportional_ratio: 0.0    # s, Seraji's proportional terms (0: off)
    leakage: 0.0               # 1/s, sigma-modification of the model parameters (0: off)
    gain_leakage: 0.05         # 1/s, of the feedback gains, back to the PD's

force_sensor:                  # 3-D force sensor at the arm's free end [§1, §2.1]: bending
                               # beams, strain gauges in 6 full Wheatstone bridges [DS]
  calibration:                 # V/N, bridge voltage per force; rows bridge_1..6, columns
                               # Fx radial, Fy tangential, Fz vertical (6 x 6 adds moments,
                               # V/(N m)); pairs of bridges per axis, 1-3 % cross-talk
    - [0.0500, 0.0012, -0.0008]
    - [-0.0490, 0.0010, 0.0015]
    - [0.0009, 0.0510, -0.0011]
    - [-0.0014, -0.0495, 0.0007]
    - [0.0011, -0.0006, 0.0480]
    - [-0.0007, 0.0013, -0.0505]
  offset: [0.120, -0.080, 0.050, 0.150, -0.110, 0.070]   # V, bridge imbalance (tared)
  drift: [2.0e-5, -1.0e-5, 1.5e-5, -2.0e-5, 1.0e-5, 0.5e-5]  # V/s, thermal drift
  noise: 0.002                 # V RMS per bridge
  adc_range: 10.0              # V, the ADC reads -10..+10 V (200 N full scale)
  adc_resolution: 0.0048828125 # V per LSB: 12 bits over 20 V
  filter_cutoff: 10.0          # Hz, first-order low-pass of the estimated wrench
  tare_time: 0.2               # s averaged at the start, while nobody touches
  handle_mass: 0.4             # kg hanging beyond the sensor (its weight is compensated)
  handle_offset: [0.06, 0.0, -0.02]  # m, its centre of mass in the sensor frame
  admittance:                  # hand guiding in teach mode [CTL]
    turntable_inertia: 3.0     # kg m^2, virtual, driven by tangential force x radius
    turntable_damping: 30.0    # N m s/rad
    arm_mass: 10.0             # kg, virtual, driven by the radial force
    arm_damping: 100.0         # N s/m
    threshold: 1.0             # N: a horizontal force below it moves nothing
    limit_fraction: 0.9        # share of the design velocity/acceleration limits kept
    position_margin: 0.002     # m or rad kept inside the stroke ends and angle limits
