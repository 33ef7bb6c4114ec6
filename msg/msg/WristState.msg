# Operator side, per hand: both direct-drive wrist axes (q7, q8) at 200 Hz, on
# /openmaster/<side>/wrist/state. Index 0 = q7 axis, 1 = q8 axis. Units: SI, temperatures in °C.

int64 stamp_ns                  # console clock, ns
uint8 side                      # 0 right, 1 left
uint8 mode                      # MODE_* below
uint8 protection                # PROTECTION_* below (the worse of the two axes)
bool motion_detected            # friction assistance gate open
float64[2] angle                # wrist joint angles with configured signs, rad
float64[2] velocity             # rad/s
float64[2] current_command      # commanded current, A
float64[2] current_reported     # drive-reported current, A
float64[2] temperature_model    # thermal-model case temperature estimate, °C
float64[2] temperature_reported # drive-reported motor temperature, °C
float64[2] copper_loss          # I²R loss, W
float64[2] duty                 # current-flow duty over the sliding window, 0 ... 1

uint8 MODE_MOTION_GATED=0
uint8 MODE_CURRENT_ON=1
uint8 PROTECTION_NORMAL=0
uint8 PROTECTION_DERATING=1
uint8 PROTECTION_CUTOFF=2
