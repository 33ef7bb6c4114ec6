# The same drivers against the protocol emulators (virtual CAN bus, pty, pipe): no hardware.
# Used by `openmaster check --devices emulated` and the integration tests.
backend: emulated
hands:
  - side: right
    arm: {name: piper_right, firmware_timeout_ms: 200}
    wrist:
      - {name: wrist_right_q7, motor_id: 2, reply_id_base: 320}
      - {name: wrist_right_q8, motor_id: 4, reply_id_base: 384}   # one V2.36-style unit
    grasp: {name: grasp_right}
    pedal: {name: clutch_right, key_code: 48}
  - side: left
    arm: {name: piper_left, firmware_timeout_ms: 200}
    wrist:
      - {name: wrist_left_q7, motor_id: 2, reply_id_base: 320}
      - {name: wrist_left_q8, motor_id: 4, reply_id_base: 320}
    grasp: {name: grasp_left}
    pedal: {name: clutch_left, key_code: 48}
