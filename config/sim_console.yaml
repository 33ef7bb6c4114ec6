# Simulated console (issue 4): the leader rig in MuJoCo with simulated devices.
# Every key is optional; the defaults are the values written here. Units in the key names.
devices: sim                 # sim: build the simulated devices (hardware: the drivers' job)
scheduler:
  physics_rate_hz: 1000      # Hz, physics step (1000–2000)
  pacing: headless           # headless (as fast as possible) | wall_clock
  real_time_factor: 1.0      # simulated s per wall s when pacing = wall_clock
world:
  physics_rate_hz: 1000      # Hz, must equal scheduler.physics_rate_hz
  chain:                     # the controller's arm model (same URDF, same loader options)
    urdf: models/console_arm.urdf
    tip_link: link_2dof
    locked_joints: [gear_1_joint, gear_2_joint]
    mass_scale: 1.0
    tool_xyz_m: [0.0, 0.072154, 0.0]
  truth:                     # seeded gap between the model and the physics
    seed: 1
    mass_error_frac: 0.05    # each body's mass × (1 ± 5 %)
    com_error_m: 0.003       # each COM coordinate ± 3 mm
    inertia_error_frac: 0.10
    payload_kg: 0.004        # unmodelled mass at the handle (207 g weighed vs 203 g in the URDF)
    payload_error_kg: 0.004
    drive_scale_range: [0.45, 1.0]   # PiPER delivered/commanded torque per joint (what S_g absorbs)
    joint_damping_nms: [0.02, 0.02, 0.02, 0.01, 0.01, 0.005]
    joint_friction_nm: [0.15, 0.15, 0.12, 0.06, 0.06, 0.04]
    joint_armature_kgm2: [0.05, 0.05, 0.03, 0.01, 0.01, 0.005]
    effort_limit_nm: [10, 10, 10, 10, 10, 10]
    wrist_stiction_nm: [0.029, 0.014]  # > wrist gravity at the 13 calibration postures (q7 ≤ 0.019 N·m)
    wrist_coulomb_nm: [0.020, 0.010]   # and stiction + gravity < 0.058 N·m (1.5 A): calibratable
    wrist_viscous_nms: [0.002, 0.001]
    wrist_armature_kgm2: [5.0e-5, 5.0e-5]
    wrist_stick_velocity_rad_s: 0.02
    wrist_motor_sign: [-1, -1]         # joint = sign · motor angle (s7, s8)
  wrist_motor:
    kt_nm_per_a: 0.0613
    delivered_ratio: 0.631
    current_limit_a: 1.5
    winding_resistance_ohm: 1.5
    thermal_capacity_j_per_k: 6.9
    thermal_resistance_k_per_w: 27.0
    ambient_c: 32.0
    initial_c: 37.0
    drive_trip_c: 80.0
  right:
    base_xyz_m: [0.0, -0.30, 0.0]
    base_rpy_rad: [0.0, 0.0, 0.0]
    q0_rad: [0.0, 1.2, -1.0, 0.0, 0.2, 0.0, 0.0, 0.0]
  left:
    base_xyz_m: [0.0, 0.30, 0.0]
    base_rpy_rad: [0.0, 0.0, 0.0]
    q0_rad: [0.0, 1.2, -1.0, 0.0, 0.2, 0.0, 0.0, 0.0]
grasp:
  rate_hz: 167.0
  counts_per_rev: 4096
  sign: 1.0
  gear_ratio: 1.0
  zero_deg: [350.0, 120.0]   # shaft angle at lever open (right crosses the 0/360 seam)
