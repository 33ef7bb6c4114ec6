# OpenMaster operator side, right hand. Every key with its unit; defaults are the paper's values
# (Table III for the arm, §III-C for the wrist) unless a comment says otherwise. Loaded strictly by
# leader::load_leader_config (unknown keys are errors). Description of each block: docs/leader.md.

side: right                      # right | left (selects this hand's Table III defaults)

model:                           # console-arm model (models/console_arm.urdf, one file for both arms)
  urdf: models/console_arm.urdf  # path; relative to the source/working directory
  base_link: ""                  # empty: URDF root (dummy_link)
  tip_link: link_2dof            # link carrying the tool point
  locked_joints: [gear_1_joint, gear_2_joint]   # grasp gears, held at 0 and folded into link_2dof
  scaled_links: [link_1dof, link_1dof_2dof, link_2dof, link_gear_1, link_gear_2]  # the wrist module
  mass_scale: 1.0                # module inertial scale, 1 (1.0 = tabulated 203 g, the model Table III
                                 # was tuned on; 1.0197 = weighed 207 g)
  tool_xyz_m: [0.0, 0.072154, 0.0]  # tool point T in link_2dof, m (wrist gimbal centre)
  tool_rpy_rad: [0.0, 0.0, 0.0]  # orientation of T in link_2dof, rad (URDF rpy)
  gravity_B_mps2: [0.0, 0.0, -9.81]  # gravity in the arm base frame B, m/s²

placement:                       # X_WB: arm base B in the console world W
  base_xyz_m: [0.0, 0.0, 0.0]    # m
  base_rpy_rad: [0.0, 0.0, 0.0]  # rad (URDF rpy: Rz·Ry·Rx)

arm:                             # Eq. (1): tau_m = S_g·g(q) + tau_b − B·qd, per joint J1..J6
  gravity_scale: [1.00, 1.15, 1.40, 1.78, 2.20, 2.00]          # S_g, 1 (Table III, R)
  bias_torque_nm: [0.0, -0.10, -0.05, 0.0, -0.20, 0.05]     # tau_b, N·m (Table III, R)
  damping_nm_s_per_rad: [0.0, 0.0, 0.0, 0.01, 0.0, 0.03]  # B, N·m·s/rad (Table III, R)
  torque_limit_nm: [8.0, 8.0, 8.0, 6.5, 6.5, 6.5]  # |tau_m| clamp, N·m (PiPER MIT range J1–3 ±8,
                                                   # J4–6 ±6.51 on fw 1.8-3…1.8-7)
  stale_after_s: 0.025           # feedback older than this is stale, s (5 periods at 200 Hz)
  gravity_hold_s: 0.05           # keep the last valid gravity torque this long, s
  recover_after_s: 0.1           # valid feedback needed to leave the damped hold, s
  hold_kp_nm_per_rad: [10.0, 10.0, 10.0, 4.0, 4.0, 2.0]  # damped-hold stiffness, N·m/rad (not in paper)
  hold_kd_nm_s_per_rad: [0.8, 0.8, 0.8, 0.3, 0.3, 0.2]   # damped-hold damping, N·m·s/rad (not in paper)
  hold_keep_gravity: true        # damped hold keeps the last valid gravity torque as feed-forward
  require_enabled: true          # feedback without the "enabled" status bit is invalid
  fault_status_mask: 0x3E        # arm_status bits that invalidate feedback (EStop, JointError,
                                 # Collision, CommError, OverTemperature)
  max_velocity_rad_s: 10.0       # |qd| above this is implausible, rad/s

wrist:                           # 2 direct-drive axes (q7, q8), LK MF4005, commanded current, motor sign
  kt_nm_per_a: 0.0613            # torque constant, N·m/A (paper)
  current_ratio: 0.631           # drive-reported / commanded current, 1 (paper: 0.631 ± 0.022)
  current_limit_a: 1.5           # |commanded current| limit per axis, A (paper)
  rate_hz: 200.0                 # loop rate, Hz
  stale_after_s: 0.025           # feedback older than this is stale, s
  mode: motion_gated             # motion_gated (final) | current_on (earlier constant holding) | off
  gravity_gain: 1.0              # scale of the gravity current i_g, 1
  friction_gain: 0.8             # share of the break-away friction current i_f given as assistance, 1
                                 # (< 1: kinetic friction, below break-away, still stops the handle)
  current_on_a: 1.5              # current_on mode: constant holding current, A
  idw_power: 2.0                 # inverse-distance-weighting exponent of the posture interpolation, 1
  axes:                          # q = sign·(motor angle − zero_offset_rad); [q7, q8]
    - {sign: -1.0, zero_offset_rad: 0.0}  # s7 = −1 (hardware-protocols §2.2 item 5)
    - {sign: -1.0, zero_offset_rad: 0.0}  # s8 = −1
  # Break-away sweep over 13 roll/yaw postures (Eq. 2: i_g = (i+ + i−)/2, i_f = (i+ − i−)/2).
  # q_rad: (q7, q8) in rad; currents in A, commanded, motor sign, [axis q7, axis q8].
  # Representative default (friction > gravity at every posture, as measured in the paper);
  # replace with the unit's own sweep.
  breakaway:
    - {q_rad: [0.0, 0.0], i_plus_a: [0.35, 0.4], i_minus_a: [-0.35, -0.4]}
    - {q_rad: [0.7854, 0.0], i_plus_a: [0.4207, 0.3941], i_minus_a: [-0.2793, -0.3941]}
    - {q_rad: [-0.7854, 0.0], i_plus_a: [0.2793, 0.3941], i_minus_a: [-0.4207, -0.3941]}
    - {q_rad: [0.0, 0.7854], i_plus_a: [0.3412, 0.5414], i_minus_a: [-0.3412, -0.2586]}
    - {q_rad: [0.0, -0.7854], i_plus_a: [0.3412, 0.2586], i_minus_a: [-0.3412, -0.5414]}
    - {q_rad: [0.7854, 0.7854], i_plus_a: [0.4119, 0.4941], i_minus_a: [-0.2705, -0.2941]}
    - {q_rad: [0.7854, -0.7854], i_plus_a: [0.4119, 0.2941], i_minus_a: [-0.2705, -0.4941]}
    - {q_rad: [-0.7854, 0.7854], i_plus_a: [0.2705, 0.4941], i_minus_a: [-0.4119, -0.2941]}
    - {q_rad: [-0.7854, -0.7854], i_plus_a: [0.2705, 0.2941], i_minus_a: [-0.4119, -0.4941]}
    - {q_rad: [1.5708, 0.0], i_plus_a: [0.45, 0.38], i_minus_a: [-0.25, -0.38]}
    - {q_rad: [-1.5708, 0.0], i_plus_a: [0.25, 0.38], i_minus_a: [-0.45, -0.38]}
    - {q_rad: [0.0, 1.5708], i_plus_a: [0.32, 0.6], i_minus_a: [-0.32, -0.2]}
    - {q_rad: [0.0, -1.5708], i_plus_a: [0.32, 0.2], i_minus_a: [-0.32, -0.6]}
  gate:                          # motion detection that gates the whole output
    velocity_filter_hz: 25.0     # low-pass of the drive velocity, Hz
    on_threshold_rad_s: 0.35     # |v| above → moving, rad/s
    off_threshold_rad_s: 0.12    # |v| below for hold_off_s → at rest, rad/s
    hold_off_s: 0.15             # s
    ramp_in_s: 0.04              # gate 0 → 1 (smoothstep), s
    ramp_out_s: 0.25             # gate 1 → 0 (smoothstep), s
  thermal:                       # first-order case-temperature model per motor (docs/leader.md)
    winding_resistance_ohm: 3.4  # R of the copper loss I²R, Ω (fitted: 1.5 A cmd at 89 % duty → 2.7 W)
    thermal_resistance_k_per_w: 15.0   # case → ambient, K/W (fitted)
    thermal_capacitance_j_per_k: 14.0  # J/K (fitted; tau = 210 s)
    ambient_c: 31.0              # °C (fitted: 0.3 W → ≈36 °C)
    initial_c: 36.0              # estimate at start, °C (replaced by the drive's reading when known)
    derate_start_c: 45.0         # the current limit falls linearly from here, °C
    derate_min_fraction: 0.3     # limit fraction just below the cut-off, 1
    cutoff_c: 48.0               # protection threshold: output 0, °C (paper)
    hysteresis_c: 3.0            # a state is left this far below its entry temperature, °C
    duty_window_s: 60.0          # sliding window of duty and mean copper loss, s
    duty_threshold_a: 0.02       # |true current| above → current flowing, A
    use_reported_temperature: true   # protect on max(estimate, drive temperature)
    heating_current: reported    # reported (drive current) | commanded_scaled (ratio × command)

grasp:                           # passive levers → geared magnet → 12-bit sensor, 167 Hz
  sign: 1.0                      # applied to the raw angle, ±1
  open_deg: 0.0                  # signed cumulative shaft angle at full opening, deg (per unit)
  closed_deg: 19.53              # at full closure, deg (per unit; 19.53° → 0.45 % per count)
  counts_per_rev: 4096.0         # sensor counts per turn, 1
  range_margin_deg: 10.0         # beyond [open, closed] by more → out of range (magnet slip), deg
  stale_after_s: 0.03            # sample older than this is stale, s (5 periods at 167 Hz)

clutch:                          # foot pedal
  debounce_s: 0.03               # raw level must be stable this long, s
  stale_after_s: 0.5             # pedal not heard from for longer → released + not ok, s
  pressed_engages: true          # true: pedal pressed = engaged (following)
  release_after_fault: true      # after a stale pedal, engage only after one release
