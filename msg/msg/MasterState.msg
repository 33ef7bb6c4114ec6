# One hand's operator state, published by the OpenMaster console at 200 Hz on
# /openmaster/<side>/master_state. Field for field the 96-byte wire layout (DESIGN.md §4); in
# CDR (XCDR1) the body is exactly those 96 bytes, no padding.
# Frames: W = console world, T = tool (handle point). Units: SI.

int64 stamp_ns          # sender steady clock at sampling, ns
uint32 seq              # +1 per sample, per hand
uint8 side              # 0 right, 1 left
uint8 clutch            # 1 engaged (following), 0 released
uint8 flags             # bit0 valid, bit1 wrist ok, bit2 grasp ok, bit3 arm ok; bits 4..7 zero
uint8 version           # layout version, 1
float64[3] position     # p_WT: tool point in W, m
float64[4] orientation  # R_WT as a unit quaternion x y z w
float64[2] wrist        # wrist joints q7, q8 with configured signs, rad
float64 grasp           # 0 open ... 1 closed

uint8 SIDE_RIGHT=0
uint8 SIDE_LEFT=1
uint8 FLAG_VALID=1
uint8 FLAG_WRIST_OK=2
uint8 FLAG_GRASP_OK=4
uint8 FLAG_ARM_OK=8
uint8 VERSION=1
