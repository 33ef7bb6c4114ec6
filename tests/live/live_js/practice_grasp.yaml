# Session config of the practice-scene grasp check (practice_grasp_check.mjs):
#   openmaster sim --scenario practice --ui 127.0.0.1:0 --web … --config practice_grasp.yaml
# The scene is the default one (piece 0 on the board at S (45, -65) mm, resting at z 804 mm).
# Only the right instrument's wrist map is offset, so that with the console wrist where the
# check's drag leaves it (the simulated hand keeps the handle's orientation, so the console wrist
# angles drift as the arm moves: q7 ≈ -0.04, q8 ≈ +0.24 rad with the grip point 6 mm above
# piece 0), the jaws point straight down (−z of S) over piece 0, as the scripted operator's grasp
# does: there the shaft is ≈ 18° from vertical and the wrist wants pitch ≈ 0.25, yaw ≈ -0.20 rad
# (from follower/instrument: jaw_orientation and wrist_pitch/yaw, with the jaw frame = shaft
# frame E · Rx(pitch) · Ry(yaw); a run with offsets 0.286 / -0.412 reached pitch 0.249, yaw -0.170
# there, 0.001 and 0.026 rad short, which these offsets add). Instrument pitch = q7 +
# pitch_offset, yaw = q8 + yaw_offset (the adapter's map, signs 1).
# (A person would twist the handle with Q/E and Z/X instead; the page sends those at its frame
# rate, which on software WebGL is too coarse for a repeatable check.)
follower:
  adapter:
    instrument_wrist:
      pitch_offset_rad: 0.287
      yaw_offset_rad: -0.438
