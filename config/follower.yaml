# OpenMaster patient side: endpoint adapters, RCM controller, instrument and the two FR3 arms.
# Loaded strictly (unknown keys are errors); every value shown is the built-in default.
# Frames: F arm base, P trocar port (z into the patient), W console world, T tool (handle).

adapter:                        # one per hand, Eq. 4 of the paper
  scale: 0.3333333333333333     # motion scale s, follower m per console m (paper: 1/3)
  scale_min: 0.05               # set_scale() range (only while released)
  scale_max: 1.0
  tool_axis_T: [0, 0, 1]        # handle axis whose incremental twist becomes instrument roll
  roll_sign: 1                  # +1 / -1
  stale_timeout_s: 0.018        # no valid MasterState for this long -> hold (stale), s; hold within 20 ms of the last sample
  max_lost_samples: 2           # more lost seq numbers in a row -> hold (sequence gap); 2 lost = 15 ms gap
  max_jump_m: 0.02              # max tool-point motion per sample period (W), m
  jaw_rate_per_s: 12.0          # jaw command rate limit (0..1 per s) once caught up
  jaw_rate_engage_per_s: 0.6    # slower rate right after engagement (no jaw snap)
  jaw_catch_up: 0.033           # |jaw - grasp| below this ends the slow phase
  instrument_wrist:             # an articulated instrument's 2-DoF wrist (the practice scene's)
    pitch_from: 0               # 0: pitch from the console wrist's q7, yaw from q8; 1: swapped
    pitch_sign: 1.0             # instrument pitch = sign * q + offset, rad
    yaw_sign: 1.0
    pitch_offset_rad: 0.0
    yaw_offset_rad: 0.0
    pitch_max_rad: 1.2          # command limits, rad
    yaw_max_rad: 1.2
    rate_rad_s: 3.0             # command rate limit, rad/s

rcm:                            # 1 kHz RCM controller
  response: lag                 # lag: dead time + first-order lag (paper platform); fast: neither
  tau_s: 0.204                  # lag time constant, s (--follower-tau SECONDS)
  dead_time_s: 0.015            # pure target delay with 'lag', s (tip ~230 ms behind in total)
  dt_s: 0.001                   # control period, s
  clik_gain_per_s: 100.0        # pose-error gain K, 1/s (K*dt < 1)
  dls_lambda: 0.02              # damped least squares damping
  nullspace_gain: 1.0           # joint-centring gain k0, rad^2/s
  velocity_fraction: 0.9        # fraction of the FR3 velocity envelope used
  position_margin_rad: 0.02     # commanded joints stay this far inside the limits, rad
  roll_min_rad: -2.6            # accepted instrument roll range, rad
  roll_max_rad: 2.6

instrument:                     # straight rigid instrument, coaxial with the flange z axis
  shaft_length_m: 0.40          # flange to tip, m
  mount_roll_rad: -0.7853981633974483   # shaft frame about flange z (roll 0 at home), rad

right:                          # each arm in its own base frame F
  trocar_F_m: [0.5545, 0.0, 0.3745]     # trocar point, m (0.25 m below the home flange)
  port_F_xyzw: [1, 0, 0, 0]             # port orientation R_FP (z_P pointing down)
  depth_min_m: 0.03                     # insertion depth range, m
  depth_max_m: 0.27
  cone_max_rad: 1.0                     # max shaft angle from z_P, rad
  workspace_min_F_m: [0.30, -0.25, 0.0] # tip target box, m
  workspace_max_F_m: [0.80, 0.25, 0.37]
  alignment_F_W: [1, 0, 0, 0, 1, 0, 0, 0, 1]   # A (row-major rotation): console W -> F
  q_home_rad: [0, 0, 0, -1.5707963267948966, 0, 1.5707963267948966, 0.7853981633974483]

left:
  trocar_F_m: [0.5545, 0.0, 0.3745]
  port_F_xyzw: [1, 0, 0, 0]
  depth_min_m: 0.03
  depth_max_m: 0.27
  cone_max_rad: 1.0
  workspace_min_F_m: [0.30, -0.25, 0.0]
  workspace_max_F_m: [0.80, 0.25, 0.37]
  alignment_F_W: [1, 0, 0, 0, 1, 0, 0, 0, 1]
  q_home_rad: [0, 0, 0, -1.5707963267948966, 0, 1.5707963267948966, 0.7853981633974483]
