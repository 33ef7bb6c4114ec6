# OpenMaster console devices, real hardware (one file per console).
# Bring up the CAN interfaces first (1 Mbit/s, automatic bus-off restart):
#   sudo ip link set can0 type can bitrate 1000000 restart-ms 100 && sudo ip link set can0 up
#   (same for can1 … can3; name the USB-CAN adapters with udev rules so they keep their names)
# Units: ms, N·m, A, deg as in each key's name; IDs as integers (0x140 = 320, 0x180 = 384).
# MF4005 generation: reply_id_base 320 (V2.35 drives, replies on 0x140 + ID) or 384 (LK V2.36,
# 0x180 + ID); status_layout stays at auto, which follows it. `openmaster check` reads the drive's
# reply and refuses a unit that answers on the other generation's ID, naming the value to set.
# Interfaces: a SocketCAN name (can0) or a USB-serial SLCAN adapter, "slcan:/dev/ttyACM0@1000000".
backend: hardware
hands:
  - side: right
    arm_can: {interface: can0}
    arm:
      name: piper_right
      firmware_override: ""          # empty: read 0x4AF and choose the MIT encoding
      variant: piper
      round_to_nearest: true
      torque_limit_nm: [8.0, 8.0, 8.0, 6.0, 6.0, 6.0]
      feedback_timeout_ms: 25
      status_timeout_ms: 50
      low_speed_timeout_ms: 250
      set_collision_level: false     # true: apply collision_level (0 off, 1-8) at activate
      collision_level: [0, 0, 0, 0, 0, 0]
      disable_on_deactivate: false
    wrist_can: {interface: can1}
    wrist:
      - {name: wrist_right_q7, motor_id: 2, reply_id_base: 320, sign: 1.0, current_limit_a: 1.5}
      - {name: wrist_right_q8, motor_id: 4, reply_id_base: 320, sign: 1.0, current_limit_a: 1.5}
    grasp:
      name: grasp_right
      path: /dev/serial/by-id/usb-Seeed_XIAO_nRF52840_Sense-if00
      format: {delimiter: ",", angle_column: 0, header_angle_name: angle}
      stale_after_ms: 50
    pedal:                           # this hand's foot pedal (the console has one per hand)
      name: clutch_right
      path: /dev/input/by-id/usb-PCsensor_FootSwitch-event-kbd
      key_code: 48        # evtest shows what your pedal sends (48 = KEY_B)
      debounce_ms: 0      # the leader's clutch logic debounces
      grab: true          # keep the key press away from the desktop
  - side: left
    arm_can: {interface: can2}
    arm:
      name: piper_left
      torque_limit_nm: [8.0, 8.0, 8.0, 6.0, 6.0, 6.0]
    wrist_can: {interface: can3}
    wrist:
      - {name: wrist_left_q7, motor_id: 2, reply_id_base: 320}
      - {name: wrist_left_q8, motor_id: 4, reply_id_base: 320}
    grasp:
      name: grasp_left
      path: /dev/serial/by-id/usb-Seeed_XIAO_nRF52840_Sense-if00-left
    pedal:
      # A second USB pedal on its own node. One multi-pedal unit on one node instead: give both
      # hands its path with each pedal's key code and grab: false (evdev gives every reader each
      # event; a grab would hide them from the other hand).
      name: clutch_left
      path: /dev/input/by-id/usb-PCsensor_FootSwitch-event-kbd-left
      key_code: 48
      debounce_ms: 0
      grab: true
