# The practice scene's articulated instrument on one follower arm (simulated follower only), per
# hand on /openmaster/<side>/follower/instrument at 100 Hz. Frame S = the follower scene (z up).
# Units: SI, angles rad. Recording and display only.

int64 stamp_ns                  # simulated time, ns
uint8 side                      # 0 right, 1 left
int8 held_piece                 # the piece both jaws touch, -1 none
bool touches_other_instrument   # any contact with the other arm's instrument this step
float64 wrist_pitch             # distal wrist pitch, rad
float64 wrist_yaw               # distal wrist yaw, rad
float64 jaw_a                   # opening of jaw a, rad (0: the inner faces meet)
float64 jaw_b                   # opening of jaw b, rad
float64 jaw_command             # commanded opening of each jaw, rad
float64[3] shaft_end            # the shaft's end (the RCM controller's tip), S, m
float64[3] shaft_axis           # unit shaft direction (flange -> shaft end), S
float64[3] base_position        # the arm's base (frame F) origin, S, m
float64 base_yaw                # F's rotation about S z, rad
float64[3] grip_position        # the point between the jaws, 60 % along them, S, m
float64[4] jaw_orientation      # jaw frame in S (z along the closed jaws, x where jaw a opens), x y z w
float64 pinch_force             # normal force of the jaws on pieces and tissue, N
float64 tissue_force            # normal force of any part of the instrument on the tissue, N
